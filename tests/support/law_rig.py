"""The law rig: GovernorLaw plus its inputs with an ideal servomotor (the measured gate is the
last command), and the input sequences that bring the law to each mode (used by the law,
self-tuning and identification tests)."""
from __future__ import annotations

from governor_fw.control import modes as M
from governor_fw.control.governor import GovernorConfig, GovernorInputs, GovernorLaw

T = 0.02


class Rig:
    """Law + inputs; the measured gate follows the command (ideal servo)."""

    def __init__(self, **cfg) -> None:
        cfg.setdefault("period", T)
        self.cfg = GovernorConfig(**cfg)
        self.law = GovernorLaw(self.cfg)
        self.inp = GovernorInputs(speed=0.0, grid_freq=1.0)
        self.gates: list[float] = []
        self.modes: list[int] = []
        self.events = 0
        self.out = None

    def step(self, n: int = 1, **changes) -> "GovernorOutputs":  # noqa: F821
        for k, v in changes.items():
            setattr(self.inp, k, v)
        for _ in range(n):
            out = self.law.step(self.inp)
            self.inp.command = 0
            self.inp.gate = out.gate_cmd
            self.gates.append(out.gate_cmd)
            self.modes.append(out.mode)
            self.events |= out.events
            self.out = out
        return out

    def pulse(self, name: str) -> None:
        self.step(**{name: True})
        self.step(**{name: False})

    # bring the law to a mode --------------------------------------------
    def starting(self) -> None:
        self.pulse("start_request")
        assert self.out.mode == M.MODE_STARTING

    def no_load(self) -> None:
        self.starting()
        self.step(50)
        self.step(speed=1.0)
        assert self.out.mode == M.MODE_NO_LOAD
        self.step(50)

    def grid(self, control: int = M.CONTROL_OPENING, power: float = 0.5) -> None:
        self.no_load()
        self.step(control_mode_request=control)
        self.step(breaker_closed=True, power=power, power_setpoint=power)
        self.step(50, control_mode_request=0)
        assert self.out.mode == M.MODE_GRID_OPENING + control - 1

    def load_rejection(self, control: int = M.CONTROL_OPENING) -> None:
        self.grid(control, power=0.6)
        self.step(breaker_closed=False, power=0.0, speed=1.02)
        assert self.out.mode == M.MODE_LOAD_REJECTION

    def normal_stop(self) -> None:
        self.no_load()
        self.pulse("stop_request")
        assert self.out.mode == M.MODE_NORMAL_STOP

    def estop(self) -> None:
        self.no_load()
        self.step(estop_request=True)
        assert self.out.mode == M.MODE_EMERGENCY_STOP

    def goto(self, mode: int) -> None:
        {
            M.MODE_STOPPED: lambda: self.step(5),
            M.MODE_STARTING: self.starting,
            M.MODE_NO_LOAD: self.no_load,
            M.MODE_GRID_OPENING: lambda: self.grid(M.CONTROL_OPENING),
            M.MODE_GRID_POWER: lambda: self.grid(M.CONTROL_POWER),
            M.MODE_GRID_FREQUENCY: lambda: self.grid(M.CONTROL_FREQUENCY),
            M.MODE_LOAD_REJECTION: self.load_rejection,
            M.MODE_NORMAL_STOP: self.normal_stop,
            M.MODE_EMERGENCY_STOP: self.estop,
        }[mode]()
        assert self.out.mode == mode

    def max_gate_jump(self) -> float:
        g = self.gates
        return max((abs(g[i] - g[i - 1]) for i in range(1, len(g))
                    if self.modes[i] != M.MODE_EMERGENCY_STOP), default=0.0)
