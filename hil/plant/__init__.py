"""The simulated hydro unit: turbine, penstock, servomotors, generator/grid, transducers.

API (used by the plant process `hil/node/` and the bench's offline tuner)::

    from hil.plant import load_plant, PlantConfigError, PlantDomainError
    plant = load_plant("configs/plants/francis_medium_head.toml")
        # PlantConfigError (a ValueError) naming the file and the key
    state = plant.reset("standstill")   # nonlinear only: n = 0, gate closed
    state = plant.reset("no_load")      # rated speed, no-load gate, breaker open, load 0
    state = plant.reset({"gate": 0.7, "speed": 1.0, "breaker": True})  # rest steady
    state = plant.step(dt, inputs)      # dt in s; inputs: dict or record with any of
        # gate_cmd (pu stroke), blade_cmd (pu stroke), load (m_g0, pu torque of the
        # isolated grid / local load), breaker (bool, closed = on the infinite bus),
        # grid_freq (pu); fields left out keep their last value (reset sets a
        # steady state: gate_cmd = gate, load = the load that holds the speed)
    readings = plant.measure(state)     # transducer outputs, pu
    coeffs = plant.linearize({"gate": 0.7})   # LinearCoefficients e_y, e_x, e_h, e_qy, e_qx, e_qh
    ss = plant.state_space({"gate": 0.7})     # StateSpace(A, B, C, D, states, inputs, outputs)
    plant.transducers.channels["gate"].range_lo / .range_hi / .current_ma(v)

`step` returns a fresh `State` (hil/plant/records.py STATE_FIELDS): t, speed,
gate, blade, power (electrical output), mech_power, torque, head, flow, load,
elec_torque, breaker, grid_freq, gate_cmd, blade_cmd, efficiency, blade_cam.
`plant.state` is the latest one. `measure` returns `Readings`: t, gate,
blade, power, head, unit_freq, grid_freq (pu; noise, offset, resolution and
saturation as configured in the plant file's [io] section, seeded).
A state that leaves the model's domain raises PlantDomainError (t, variable).

`state_space(coefficients, T_w, T_a, e_g, T_y, T_p, basis)` and
`discretize_zoh(A, B, dt)` (hil.plant.linear) are the tuner's building blocks.
See hil/plant/README.md for the models and the plant file format.
"""
from __future__ import annotations

from pathlib import Path

from hil.plant.config import PlantConfig, PlantConfigError, PlantDomainError, config_from_dict, load_config
from hil.plant.linear import LinearCoefficients, LinearPlant, StateSpace, discretize_zoh, state_space
from hil.plant.nonlinear import NonlinearPlant
from hil.plant.records import Inputs, Readings, State, READING_FIELDS, STATE_FIELDS
from hil.plant.transducers import TransducerSet

__all__ = [
    "load_plant", "plant_from_dict", "PlantConfigError", "PlantDomainError", "PlantConfig",
    "LinearPlant", "NonlinearPlant", "LinearCoefficients", "StateSpace", "state_space",
    "discretize_zoh", "Inputs", "State", "Readings", "STATE_FIELDS", "READING_FIELDS",
]


def _build(cfg: PlantConfig):
    tr = TransducerSet(cfg)
    if cfg.model == "linear":
        return LinearPlant(cfg, tr)
    return NonlinearPlant(cfg, tr)


def load_plant(path: str | Path):
    """Load and validate a plant file; returns a LinearPlant or NonlinearPlant
    reset to its default operating point. PlantConfigError on any bad value."""
    return _build(load_config(path))


def plant_from_dict(doc: dict, path: str = "<dict>"):
    """Same as load_plant for an already-parsed plant document (tests, tools)."""
    return _build(config_from_dict(doc, path))
