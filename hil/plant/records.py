"""State, input and reading records of the plant (all per-unit, times in s)."""
from __future__ import annotations

import math

STATE_FIELDS = (
    "t",           # s, simulated time at the end of the step
    "speed",       # pu, unit speed n (1.0 = rated)
    "gate",        # pu, guide-vane servomotor stroke y, 0..1
    "blade",       # pu, runner-blade servomotor stroke, 0..1 (0 for non-Kaplan units)
    "power",       # pu, generator electrical output (what the power transducer sees)
    "mech_power",  # pu, turbine mechanical power P_m = m_t * n
    "torque",      # pu, turbine torque m_t
    "head",        # pu, head at the turbine (1.0 = rated static head)
    "flow",        # pu, turbine flow q
    "load",        # pu, isolated-grid / local load m_g0 as applied (input)
    "elec_torque", # pu, generator electrical torque m_e
    "breaker",     # bool, generator breaker closed (unit on the infinite bus)
    "grid_freq",   # pu, grid frequency as applied (input)
    "gate_cmd",    # pu, guide-vane command as applied (input, before stroke limits)
    "blade_cmd",   # pu, runner-blade command as applied (input)
    "efficiency",  # pu, relative efficiency factor (1.0 on cam / non-Kaplan)
    "blade_cam",   # pu, the on-cam blade stroke f(gate, head) (0 for non-Kaplan)
)

READING_FIELDS = ("t", "gate", "blade", "power", "head", "unit_freq", "grid_freq")


class State:
    """One plant state sample (see STATE_FIELDS for units). A fresh record per step."""

    __slots__ = STATE_FIELDS

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in STATE_FIELDS}

    def __repr__(self) -> str:
        return "State(" + ", ".join(f"{k}={getattr(self, k)!r}" for k in STATE_FIELDS) + ")"


class Readings:
    """Transducer outputs in engineering per-unit (see READING_FIELDS)."""

    __slots__ = READING_FIELDS

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in READING_FIELDS}

    def __repr__(self) -> str:
        return "Readings(" + ", ".join(f"{k}={getattr(self, k)!r}" for k in READING_FIELDS) + ")"


class Inputs:
    """Plant inputs held (zero-order) over one step. A dict with the same keys works too."""

    __slots__ = ("gate_cmd", "blade_cmd", "load", "breaker", "grid_freq")

    def __init__(self, gate_cmd=0.0, blade_cmd=0.0, load=0.0, breaker=False, grid_freq=1.0):
        self.gate_cmd = gate_cmd
        self.blade_cmd = blade_cmd
        self.load = load
        self.breaker = breaker
        self.grid_freq = grid_freq


_isfinite = math.isfinite


class InputLatch:
    """Holds the last applied inputs; a step's inputs may omit any of them."""

    __slots__ = ("gate_cmd", "blade_cmd", "load", "breaker", "grid_freq")

    def __init__(self):
        self.gate_cmd = 0.0
        self.blade_cmd = 0.0
        self.load = 0.0
        self.breaker = False
        self.grid_freq = 1.0

    def update(self, inputs) -> None:
        """Take the fields present in `inputs` (dict or record); ValueError on non-finite."""
        if inputs is None:
            return
        if isinstance(inputs, dict):
            get = inputs.get
            g = get("gate_cmd", self.gate_cmd)
            b = get("blade_cmd", self.blade_cmd)
            ld = get("load", self.load)
            br = get("breaker", self.breaker)
            gf = get("grid_freq", self.grid_freq)
            unknown = set(inputs) - {"gate_cmd", "blade_cmd", "load", "breaker", "grid_freq"}
            if unknown:
                raise ValueError(f"plant inputs: unknown field(s) {sorted(unknown)}")
        else:
            g = getattr(inputs, "gate_cmd", self.gate_cmd)
            b = getattr(inputs, "blade_cmd", self.blade_cmd)
            ld = getattr(inputs, "load", self.load)
            br = getattr(inputs, "breaker", self.breaker)
            gf = getattr(inputs, "grid_freq", self.grid_freq)
        g = float(g); b = float(b); ld = float(ld); gf = float(gf)
        if not (_isfinite(g) and _isfinite(b) and _isfinite(ld) and _isfinite(gf)):
            bad = [k for k, v in (("gate_cmd", g), ("blade_cmd", b), ("load", ld), ("grid_freq", gf)) if not _isfinite(v)]
            raise ValueError(f"plant inputs: non-finite {', '.join(bad)}")
        if gf < 0:
            raise ValueError(f"plant inputs: grid_freq = {gf} < 0")
        self.gate_cmd = g
        self.blade_cmd = b
        self.load = ld
        self.breaker = bool(br)
        self.grid_freq = gf
