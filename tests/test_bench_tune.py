"""Offline tuner (hil-bench tune) against known results: Hovey's stability boundary, Kundur's rule."""
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from hil.bench import tune as T
from hil.plant import plant_from_dict
from tests.support.bench_cli import bench_cli

REPO = Path(__file__).resolve().parent.parent


def ideal_unit(T_w: float, T_M: float, T_y: float = 0.02) -> dict:
    """Kundur's ideal unit: the textbook plant file with no self-regulation (e_x = e_g = 0)."""
    doc = tomllib.loads((REPO / "configs/plants/textbook_linear.toml").read_text(encoding="utf-8"))
    doc["linear"]["e_x"] = 0.0
    doc["penstock"]["T_w"] = T_w
    doc["unit"]["T_a"] = T_M
    doc["unit"]["e_g"] = 0.0
    doc["servo"]["T_y"] = T_y
    doc["servo"]["T_p"] = 0.0
    return doc


def model(T_w, T_M, period=0.02, T_y=0.02):
    plant = plant_from_dict(ideal_unit(T_w, T_M, T_y))
    return T.loop_model(plant.state_space(None), period, "speed", 0.0)


def test_kundur_rule_values():
    R_T, T_R = T.kundur_rule(1.0, 8.0)
    assert R_T == pytest.approx(2.3 / 8.0) and T_R == pytest.approx(5.0)
    R_T, T_R = T.kundur_rule(3.0, 8.0)
    assert R_T == pytest.approx((2.3 - 0.3) * 3.0 / 8.0) and T_R == pytest.approx((5.0 - 1.0) * 3.0)


@pytest.mark.parametrize("T_w", [1.0, 2.0])
def test_optimum_is_near_kundur_when_the_criterion_matches(T_w):
    """ITAE of the speed after a load step with closed-loop damping >= 0.5 (PI, b_p = 0)
    lands near Kundur's transient-droop rule (Hovey's optimum for isolated operation)."""
    T_M = 8.0
    best = T.optimize_gains(model(T_w, T_M), T_w, T_M, zeta_min=0.5, form="pi")
    R_T, T_R = T.kundur_rule(T_w, T_M)
    assert best["meets_margin"] and best["stable"]
    assert best["kp"] == pytest.approx(1.0 / R_T, rel=0.15)
    assert best["ti"] == pytest.approx(T_R, rel=0.30)
    assert best["zeta"] >= 0.5 - 1e-6
    # and it is better than the rule by its own criterion
    assert best["itae"] <= best["kundur"]["itae"] + 1e-9
    # the answer respects Hovey's boundary
    assert T.hovey_stable(best["kp"], best["kp"] / best["ti"], T_w, T_M)


def test_tuner_stability_agrees_with_hovey_boundary():
    """The tuner's discrete closed loop (T = 5 ms, fast servomotor) is stable exactly where the
    continuous Routh-Hurwitz (Hovey) boundary says so, away from a +-10 % band around it."""
    T_w, T_M = 2.0, 8.0
    m = model(T_w, T_M, period=0.005, T_y=0.005)
    checked = 0
    for kp in np.linspace(0.3, 3.8, 15):
        for ti in np.geomspace(0.5, 40.0, 15):
            ki = kp / ti
            stable_c = T.hovey_stable(kp, ki, T_w, T_M)
            # distance from the boundary: both neighbours (+-10 % in kp and ki) must agree
            if any(T.hovey_stable(kp * a, ki * b, T_w, T_M) != stable_c for a in (0.9, 1.1) for b in (0.9, 1.1)):
                continue
            A, _, _, _ = T.closed_loop(m, kp, ti, 0.0)
            rho, _ = T.damping(A, m.period)
            assert (rho < 1.0) == stable_c, (kp, ti, rho)
            checked += 1
    assert checked > 100


def test_hovey_boundary_closed_form():
    # Kp above T_M / T_w is unstable whatever the integral (the a2 coefficient turns negative)
    assert not T.hovey_stable(4.1, 0.01, 2.0, 8.0)
    assert T.hovey_stable(1.0, 0.05, 2.0, 8.0)
    assert not T.hovey_stable(1.0, 1.0, 2.0, 8.0)


def test_power_criterion_is_stable_and_damped():
    plant = plant_from_dict(ideal_unit(1.25, 7.0, T_y=0.5))
    m = T.loop_model(plant.state_space(None, bus=True), 0.02, "power", 0.04)
    best = T.optimize_gains(m, 1.25, 7.0, zeta_min=0.8, form="pi")
    assert best["meets_margin"] and best["zeta"] >= 0.8 - 1e-6
    # the power error after a unit set-point step decays to zero
    A, b, c, off = T.closed_loop(m, best["kp"], best["ti"], 0.0)
    x = T.load_step_response(A, b, c, 3000, offset=off)
    assert abs(x[0] + 1.0) < 1e-9 and abs(x[-1]) < 1e-3


def test_cli_writes_a_table_the_firmware_accepts(tmp_path):
    out = tmp_path / "adt.parm"
    done = bench_cli("tune", "--plant", REPO / "configs/plants/francis_medium_head.toml", "--criterion", "power",
                     "--form", "pi", "--zeta-min", "0.85", "--out", out)
    assert done.returncode == 0, done.stderr
    from governor_fw.params.parmfile import load_parm  # the firmware's own loader
    values = load_parm(str(out))
    assert values["ADT_ENABLE"] == 1
    kp = np.array([[values[f"ADT_KP_H{i}P{j}"] for j in (1, 2, 3)] for i in (1, 2, 3)])
    ki = np.array([[values[f"ADT_KI_H{i}P{j}"] for j in (1, 2, 3)] for i in (1, 2, 3)])
    assert np.all(kp > 0) and np.all(ki > 0)
    # a Francis unit needs more gain at part load (smaller gate-to-power gain of the water column)
    assert np.all(kp[:, 0] > kp[:, 2])
    assert out.with_suffix(".json").is_file()
    bad = bench_cli("tune", "--plant", tmp_path / "none.toml", "--out", out)
    assert bad.returncode == 2 and "none.toml" in bad.stderr
