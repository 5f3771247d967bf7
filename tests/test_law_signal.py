"""Input hold, the two dead bands, limiter, ramps, opening limit (the error signal itself: test_law_governor.py)."""

from __future__ import annotations

import math

import pytest

from governor_fw.control.signal import (
    ArtificialDeadBand, FrequencyDeadBand, Limiter, OpeningLimit, RateLimiter, SignalHold,
)


def test_signal_hold_keeps_the_last_good_value_for_the_hold_then_loses_it():
    h = SignalHold(1.0, 2)
    assert h.lost and not h.ok and h.value == 1.0          # lost until a first good sample
    assert h.update(0.5, True) == 0.5 and h.ok and not h.lost
    assert h.update(0.7, False) == 0.5 and not h.ok and not h.lost and not h.nan
    assert h.update(math.nan, True) == 0.5 and h.nan and not h.lost    # flagged valid, not finite
    assert h.update(math.inf, True) == 0.5 and h.lost                   # the third bad sample in a row
    assert h.update(0.6, True) == 0.6 and h.ok and not h.lost and not h.nan
    h.hold_ticks = 0                                                    # reconfigured: no hold
    assert h.update(0.8, False) == 0.6 and h.lost


def test_frequency_dead_band_is_a_measurement_band_without_offset():
    db = FrequencyDeadBand(0.001)
    assert db.apply(1.0, 1.0008) == 1.0           # inside: taken as the set point
    assert db.apply(1.0, 0.9991) == 1.0
    assert db.apply(1.0, 1.0015) == 1.0015        # outside: measurement unchanged (step)
    assert db.apply(1.0, 0.998) == 0.998
    assert FrequencyDeadBand(0.0).apply(1.0, 1.00001) == 1.00001
    assert math.isnan(db.apply(1.0, math.nan))


def test_artificial_dead_band_is_continuous_on_the_error():
    adb = ArtificialDeadBand(0.002)
    assert adb.apply(0.0015) == 0.0
    assert adb.apply(-0.002) == 0.0
    assert adb.apply(0.005) == pytest.approx(0.003)     # reduced by the band: no step
    assert adb.apply(-0.005) == pytest.approx(-0.003)
    # continuity at the edges
    assert abs(adb.apply(0.002 + 1e-9)) < 2e-9
    assert math.isnan(adb.apply(math.nan))


def test_dead_band_validation():
    for cls in (FrequencyDeadBand, ArtificialDeadBand):
        with pytest.raises(ValueError):
            cls(-0.001)
        with pytest.raises(ValueError):
            cls(math.nan)


def test_limiter_clamps_flags_and_never_passes_nan():
    lim = Limiter(0.0, 1.0)
    assert lim.apply(0.5) == 0.5 and not lim.active
    assert lim.apply(1.2) == 1.0 and lim.active
    assert lim.apply(-0.1) == 0.0 and lim.active
    lim.apply(0.7)
    assert lim.apply(math.nan) == 0.7 and lim.fault
    assert lim.apply(0.3) == 0.3 and not lim.fault
    with pytest.raises(ValueError):
        Limiter(1.0, 0.0)
    with pytest.raises(ValueError):
        Limiter(0.0, math.inf)


def test_rate_limiter_ramps_power_setpoint():
    r = RateLimiter(0.02, 0.05, 0.02, 0.0)
    vals = [r.step(0.5) for _ in range(1500)]
    steps = [b - a for a, b in zip([0.0] + vals, vals)]
    assert max(steps) == pytest.approx(0.02 * 0.02)
    assert vals[-1] == 0.5
    # 0.5 pu at 0.02 pu/s takes 25 s = 1250 ticks
    assert vals[1248] < 0.5 and vals[1250] == 0.5
    down = [r.step(0.0) for _ in range(10)]
    assert 0.5 - down[0] == pytest.approx(0.05 * 0.02)
    held = r.value
    assert r.step(math.nan) == held
    with pytest.raises(ValueError):
        RateLimiter(0.0, 1.0, 0.02)
    with pytest.raises(ValueError):
        RateLimiter(1.0, 1.0, 0.0)
    assert RateLimiter(math.inf, math.inf, 0.02).step(3.0) == 3.0


def test_opening_limit_moves_at_its_rate_and_clips():
    ol = OpeningLimit(0.3, 0.1, 0.02)
    assert ol.apply(0.5) == 0.3 and ol.active
    assert ol.apply(0.2) == 0.2 and not ol.active
    for _ in range(100):
        ol.step(1.0)
    assert ol.value == pytest.approx(0.3 + 0.1 * 0.02 * 100)
    ol.step(5.0)            # targets clamped to [0, 1]
    for _ in range(1000):
        ol.step(5.0)
    assert ol.value == 1.0
    with pytest.raises(ValueError, match="opening_limit"):
        OpeningLimit(1.5, 0.1, 0.02)
