"""Limits the judge looks up instead of taking them as a number from the scenario.

A criterion writes `max = "<name>"` with one of LOOKUPS; the value comes from
the scenario's plant file (hil/bench/criteria.py, at validation, before any
process starts). Each lookup says which plant-file key it reads.

`head_rise_band`: the largest head rise allowed on a load rejection, % of the
static head, by the unit's rated head H_r in metres (`[penstock] rated_head_m`):
the regulation-guarantee band of the Chinese hydropower design code DL/T 5186
("水力发电厂机电设计规范", maximum spiral-case pressure rise on load rejection):

    H_r < 20 m: 70 .. 100 %    20 .. 40 m: 70 .. 50 %    40 .. 100 m: 50 .. 30 %
    100 .. 300 m: 30 .. 25 %   > 300 m: below 25 %

The code gives each band's ends (the higher head, the lower figure); inside a
band the figure is read linearly in H_r between its ends. Below 20 m the
band's strict end (70 %) is taken, above 300 m 25 %. The unit's own limit is
that of its regulation-guarantee calculation; this band is what it must lie in.
"""
from __future__ import annotations

import math

# (H_r from, H_r to in m, rise at the lower head, rise at the higher head, %)
HEAD_RISE_BANDS: tuple[tuple[float, float, float, float], ...] = (
    (20.0, 40.0, 70.0, 50.0),
    (40.0, 100.0, 50.0, 30.0),
    (100.0, 300.0, 30.0, 25.0),
)
HEAD_RISE_BELOW_20M = 70.0   # % (the band 70 .. 100 %: its strict end)
HEAD_RISE_ABOVE_300M = 25.0  # % ("below 25 %")
HEAD_RISE_SOURCE = "DL/T 5186 regulation-guarantee band of the maximum pressure rise on load rejection"


def head_rise_band(rated_head_m: float) -> float:
    """Largest head rise on a load rejection, % of the static head, for rated head H_r in m."""
    if not (math.isfinite(rated_head_m) and rated_head_m > 0):
        raise ValueError(f"head_rise_band: rated head must be > 0 m, got {rated_head_m!r}")
    if rated_head_m < HEAD_RISE_BANDS[0][0]:
        return HEAD_RISE_BELOW_20M
    for lo, hi, at_lo, at_hi in HEAD_RISE_BANDS:
        if rated_head_m <= hi:
            return at_lo + (at_hi - at_lo) * (rated_head_m - lo) / (hi - lo)
    return HEAD_RISE_ABOVE_300M


# name -> (plant-file section, key, function of that value, what it is)
LOOKUPS = {
    "head_rise_band": ("penstock", "rated_head_m", head_rise_band, HEAD_RISE_SOURCE),
}
