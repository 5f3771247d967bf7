"""The unit's surroundings the scenario sets: isolated-grid load m_g0, grid frequency and static
head h_0, each a step or a ramp (docs/DESIGN.md "Scenario files": ``load``, ``grid_freq``,
``static_head``).
"""
from __future__ import annotations

ACTIONS = frozenset(("load", "grid_freq", "static_head"))


def _ramp_toward(value: float, target: float, step: float) -> float:
    """One tick of a ramp: value moved by at most step (> 0) towards target."""
    if abs(target - value) <= step:
        return target
    return value + (step if target > value else -step)


def _ramp_of(e) -> tuple[float, str]:
    """(rate, log label) of an event with a value and an optional ramp (pu/s; 0 = a step)."""
    ramp = e.fields.get("ramp")
    return (abs(float(ramp)) if ramp else 0.0), f"{e.action}={e.value}" + (f"@{ramp}" if ramp else "")


class SiteConditions:
    """Load, grid frequency and static head applied to the plant (pu), with their ramps (pu/s)."""

    __slots__ = ("plant", "load", "grid_freq", "grid_target", "grid_ramp", "head_now", "head_target", "head_ramp")

    def __init__(self, plant, state) -> None:
        """From the plant's initial ``state``; the static head from the plant's h0 (1 without)."""
        self.plant = plant
        self.load = float(getattr(state, "load", 0.0))
        self.grid_freq = float(getattr(state, "grid_freq", 1.0))
        self.grid_target = self.grid_freq
        self.grid_ramp = 0.0
        self.head_target = float(getattr(plant, "h0", 1.0))
        self.head_now = self.head_target
        self.head_ramp = 0.0

    def apply(self, e) -> str:
        """Apply scenario event ``e`` (an action in ACTIONS); its label for the trace."""
        a = e.action
        if a == "load":
            self.load = float(e.value)
            return f"load={e.value}"
        if a == "grid_freq":
            self.grid_target = float(e.value)
            self.grid_ramp, label = _ramp_of(e)
            if not self.grid_ramp:
                self.grid_freq = self.grid_target
            return label
        self.head_target = float(e.value)        # static_head
        self.head_ramp, label = _ramp_of(e)
        if not self.head_ramp:
            self.head_now = self.head_target
            self.plant.set_static_head(self.head_now)
        return label

    def step(self, period: float) -> None:
        """The ramps' progress over one period (s), after the plant stepped."""
        if self.grid_ramp > 0.0 and self.grid_freq != self.grid_target:
            self.grid_freq = _ramp_toward(self.grid_freq, self.grid_target, self.grid_ramp * period)
        if self.head_ramp > 0.0 and self.head_now != self.head_target:
            self.head_now = _ramp_toward(self.head_now, self.head_target, self.head_ramp * period)
            self.plant.set_static_head(self.head_now)
