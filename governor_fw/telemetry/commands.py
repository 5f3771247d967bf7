"""COMMAND_LONG -> COMMAND_ACK: one handler per MAVLink command in a dispatch table; accepted
commands are posted to the control task's mailbox as ``GovernorInputs.command`` codes
(docs/MAVLINK.md, "Commands")."""

from __future__ import annotations

import math
import os

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402  (after MAVLINK20)

from governor_fw.control import governor as gov  # noqa: E402
from governor_fw.control import modes  # noqa: E402
from governor_fw.params.store import SAVE_FAILED  # noqa: E402
from governor_fw.telemetry.audit import command_text  # noqa: E402

__all__ = ["CommandHandler", "COMMANDS", "UNIT_COMMANDS", "CMD_POWER_SETPOINT", "CMD_FREQ_SETPOINT"]

# mailbox codes beyond the law's CMD_* (value = set point, pu; control/codes.py): the app
# applies them to GovernorInputs.power_setpoint / freq_setpoint (LCU set point override)
from governor_fw.control.codes import CMD_FREQ_SETPOINT, CMD_POWER_SETPOINT  # noqa: E402

# MAV_CMD_USER_1 param1 -> the law's command
UNIT_COMMANDS = {1: gov.CMD_START, 2: gov.CMD_STOP, 3: gov.CMD_ESTOP, 4: gov.CMD_ESTOP_RESET,
                 5: gov.CMD_FAULT_RESET, 6: gov.CMD_IDENT_START, 7: gov.CMD_IDENT_STOP}
COMMANDS = {
    mavlink.MAV_CMD_USER_1: "unit command: param1 1 start, 2 stop, 3 emergency stop, 4 e-stop reset, 5 fault reset, "
                            "6 identification test start, 7 identification test stop",
    mavlink.MAV_CMD_USER_2: "grid control mode: param1 1 opening, 2 power, 3 frequency (breaker closed only)",
    mavlink.MAV_CMD_USER_3: "set points: param1 power set point Pc pu (breaker closed, NaN = unchanged), param2 frequency set point X0 pu (NaN or 0 = unchanged)",
    mavlink.MAV_CMD_USER_4: "regulation algorithm: param1 0 positional, 1 incremental, 2 pseudo-incremental, 3 analog-equivalent",
    mavlink.MAV_CMD_USER_5: "adaptive gain table: param1 0 off, 1 on",
    mavlink.MAV_CMD_DO_FLIGHTTERMINATION: "emergency stop: param1 1 (any mode)",
    mavlink.MAV_CMD_PREFLIGHT_STORAGE: "parameters: param1 1 save EEPROM now, 2 wipe to defaults (unit stopped only)",
    mavlink.MAV_CMD_REQUEST_MESSAGE: "param1 message id 0 (HEARTBEAT) or 2 (SYSTEM_TIME): sent at the next service call",
    mavlink.MAV_CMD_DO_PAUSE_CONTINUE: "lockstep hold (--lockstep-hold): param1 0 hold before the next tick, 1 continue "
                                       "to the tick param2 and hold there (NaN or < 0: run free)",
}

_GRID_MODES = (modes.MODE_GRID_OPENING, modes.MODE_GRID_POWER, modes.MODE_GRID_FREQUENCY)
_RUNNING = (modes.MODE_STARTING, modes.MODE_NO_LOAD, modes.MODE_LOAD_REJECTION) + _GRID_MODES
_REGULATED = (modes.MODE_NO_LOAD,) + _GRID_MODES    # where an identification test may run
_POWER_SP_RANGE = (0.0, 1.5)    # pu, Pc
_FREQ_SP_RANGE = (0.8, 1.2)     # pu, X0

_ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
_DENIED = mavlink.MAV_RESULT_DENIED
_TEMP = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
_IN_PROGRESS = mavlink.MAV_RESULT_IN_PROGRESS
_NOT_AUDITED = (mavlink.MAV_CMD_REQUEST_MESSAGE,)   # a read: nothing changes in the unit
_HOLD_TICK_MAX = 1 << 24    # param2 is a float32: whole numbers exact below 2^24
_NO_HOLD = -1               # kernel/hold.py NO_HOLD (the link takes the record, not the kernel)


def _mode_name(mode: int) -> str:
    return modes.MODE_NAMES[mode] if 0 <= mode < len(modes.MODE_NAMES) else str(mode)


class CommandHandler:
    """Each handler: (param1, param2, mode) -> (MAV_RESULT, [(mailbox code, value)...] or None, reason)."""

    __slots__ = ("store", "transport", "outbox", "stream", "counters", "post_command", "hold", "_table",
                 "_hold_ack_due", "_hold_sys", "_hold_comp")

    def __init__(self, store, transport, outbox, stream, *, post_command=None, hold=None) -> None:
        """``post_command``: the kernel Mailbox's post (code, value) -> bool, or None (refused, "mailbox full");
        ``hold``: the kernel TickHold (lockstep hold), or None."""
        self.store = store
        self.transport = transport
        self.outbox = outbox
        self.stream = stream
        self.counters = transport.counters
        self.post_command = post_command
        self.hold = hold
        self._hold_ack_due = False   # a "continue to tick K" waits for its final COMMAND_ACK
        self._hold_sys = 0
        self._hold_comp = 0
        self._table = {
            mavlink.MAV_CMD_USER_1: self._unit_command,
            mavlink.MAV_CMD_DO_FLIGHTTERMINATION: self._flight_termination,
            mavlink.MAV_CMD_USER_2: self._control_mode,
            mavlink.MAV_CMD_USER_3: self._setpoints,
            mavlink.MAV_CMD_USER_4: self._algorithm,
            mavlink.MAV_CMD_USER_5: self._adaptive,
            mavlink.MAV_CMD_PREFLIGHT_STORAGE: self._storage,
            mavlink.MAV_CMD_REQUEST_MESSAGE: self._request_message,
        }

    def command(self, msg, mode: int, tick: int = 0) -> None:
        """Decide, post what was accepted, count, and queue the COMMAND_ACK (and a refusal text, or
        the audit text naming ``tick``, the next control task's)."""
        cmd = msg.command
        if cmd == mavlink.MAV_CMD_DO_PAUSE_CONTINUE and self.hold is not None and self.hold.enabled:
            self._pause_continue(msg, tick)
            return
        handler = self._table.get(cmd)
        if handler is None:
            result, posts, reason = mavlink.MAV_RESULT_UNSUPPORTED, None, ""
        else:
            result, posts, reason = handler(msg.param1, msg.param2, mode)
        if result == _ACCEPTED and posts:
            ok = True
            for code, value in posts:
                if self.post_command is None or not self.post_command(code, value):
                    ok = False
            if not ok:
                result, reason = _TEMP, "command mailbox full"
        if result == _ACCEPTED:
            self.counters["commands_accepted"] += 1
            if cmd not in _NOT_AUDITED:
                self.outbox.statustext(mavlink.MAV_SEVERITY_NOTICE, command_text(
                    tick, msg.get_srcSystem(), msg.get_srcComponent(), cmd, msg.param1,
                    msg.param2 if cmd == mavlink.MAV_CMD_USER_3 else None))
        else:
            self._refused(cmd, reason)
        self._ack(cmd, result, 0, msg.get_srcSystem(), msg.get_srcComponent())

    def _refused(self, cmd: int, reason: str) -> None:
        self.counters["commands_refused"] += 1
        if reason:
            self.outbox.refusal_text(mavlink.MAV_SEVERITY_WARNING, f"cmd {cmd} refused: {reason}")

    def _ack(self, cmd: int, result: int, result_param2: int, sysid: int, compid: int) -> None:
        self.outbox.reply(self.transport.mav.command_ack_encode(cmd, result, 0, result_param2, sysid, compid))

    # -- the lockstep hold (kernel/hold.py) ---------------------------------------------------------
    def _pause_continue(self, msg, tick: int) -> None:
        """MAV_CMD_DO_PAUSE_CONTINUE: param1 0 = hold before the next tick (``tick``), 1 = continue and
        hold before tick param2 (NaN or < 0: run free). A hold still ahead is acknowledged
        IN_PROGRESS (result_param2 = its tick), then ACCEPTED with the same tick once the super-loop
        holds there (``hold_reached``); a hold already in force, or none, ACCEPTED at once."""
        cmd = msg.command
        src, comp = msg.get_srcSystem(), msg.get_srcComponent()
        p1, p2 = msg.param1, msg.param2
        if p1 == 0.0:
            target = tick
        elif p1 == 1.0:
            if p2 != p2 or p2 < 0.0:
                target = _NO_HOLD
            elif not (float(p2).is_integer() and p2 < _HOLD_TICK_MAX):
                self._refused(cmd, f"hold tick {p2!r}: a whole number below 2^24")
                self._ack(cmd, _DENIED, 0, src, comp)
                return
            else:
                target = int(p2)
        else:
            self._refused(cmd, "param1 must be 0 (pause) or 1 (continue)")
            self._ack(cmd, _DENIED, 0, src, comp)
            return
        hold = self.hold
        if target != _NO_HOLD and target < tick:
            self._refused(cmd, f"hold tick {target} passed (next {tick})")
            self._ack(cmd, _DENIED, tick, src, comp)
            return
        hold.move(target)
        self.counters["commands_accepted"] += 1
        if target == _NO_HOLD or hold.reached():
            self._hold_ack_due = False
            self._ack(cmd, _ACCEPTED, target, src, comp)
        else:
            self._hold_ack_due = True
            self._hold_sys, self._hold_comp = src, comp
            self._ack(cmd, _IN_PROGRESS, target, src, comp)

    def hold_reached(self) -> None:
        """Each pass: the final COMMAND_ACK of a "continue to tick K" once the super-loop holds before K."""
        hold = self.hold
        if self._hold_ack_due and hold is not None and hold.reached():
            self._hold_ack_due = False
            self._ack(mavlink.MAV_CMD_DO_PAUSE_CONTINUE, _ACCEPTED, hold.at, self._hold_sys, self._hold_comp)

    # -- the handlers ---------------------------------------------------------------------------------
    @staticmethod
    def _unit_command(p1: float, _p2: float, mode: int):
        code = UNIT_COMMANDS.get(int(p1)) if p1 == p1 and float(p1).is_integer() else None
        if code is None:
            return _DENIED, None, f"unit command {p1!r} unknown"
        if code == gov.CMD_START and mode != modes.MODE_STOPPED:
            return _TEMP, None, f"start only when stopped ({_mode_name(mode)})"
        if code == gov.CMD_STOP and mode not in _RUNNING:
            return _TEMP, None, f"nothing to stop ({_mode_name(mode)})"
        if code == gov.CMD_IDENT_START and mode not in _REGULATED:
            return _TEMP, None, f"ident test: no load or grid only ({_mode_name(mode)})"
        if code == gov.CMD_ESTOP_RESET and mode != modes.MODE_EMERGENCY_STOP:
            return _TEMP, None, f"no e-stop to reset ({_mode_name(mode)})"
        return _ACCEPTED, [(code, 0.0)], ""

    @staticmethod
    def _flight_termination(p1: float, _p2: float, _mode: int):
        if p1 == 1.0:          # exactly 1 (docs/MAVLINK.md): anything else is refused
            return _ACCEPTED, [(gov.CMD_ESTOP, 0.0)], ""
        return _DENIED, None, "param1 must be 1"

    @staticmethod
    def _control_mode(p1: float, _p2: float, mode: int):
        if p1 not in (1.0, 2.0, 3.0):
            return _DENIED, None, "control mode must be 1, 2 or 3"
        if mode not in _GRID_MODES:
            return _TEMP, None, f"breaker open ({_mode_name(mode)})"
        return _ACCEPTED, [(gov.CMD_CONTROL_OPENING + int(p1) - 1, 0.0)], ""

    @staticmethod
    def _setpoints(p1: float, p2: float, mode: int):
        posts = []
        if p1 == p1:   # not NaN
            if not (math.isfinite(p1) and _POWER_SP_RANGE[0] <= p1 <= _POWER_SP_RANGE[1]):
                return _DENIED, None, "power set point outside 0..1.5 pu"
            if mode not in _GRID_MODES:
                return _TEMP, None, f"power set point: breaker open ({_mode_name(mode)})"
            posts.append((CMD_POWER_SETPOINT, float(p1)))
        if p2 == p2 and p2 != 0.0:   # NaN or 0 (never a valid X0): unchanged
            if not (math.isfinite(p2) and _FREQ_SP_RANGE[0] <= p2 <= _FREQ_SP_RANGE[1]):
                return _DENIED, None, "frequency set point outside 0.8..1.2 pu"
            posts.append((CMD_FREQ_SETPOINT, float(p2)))
        if not posts:
            return _DENIED, None, "no set point given"
        return _ACCEPTED, posts, ""

    @staticmethod
    def _algorithm(p1: float, _p2: float, mode: int):
        if p1 not in (0.0, 1.0, 2.0, 3.0):
            return _DENIED, None, "algorithm must be 0..3"
        if mode == modes.MODE_EMERGENCY_STOP:
            return _TEMP, None, "not during emergency stop"
        return _ACCEPTED, [(gov.CMD_ALGORITHM_POSITIONAL + int(p1), 0.0)], ""

    @staticmethod
    def _adaptive(p1: float, _p2: float, _mode: int):
        if p1 not in (0.0, 1.0):
            return _DENIED, None, "adaptive must be 0 or 1"
        return _ACCEPTED, [(gov.CMD_ADAPTIVE_ON if p1 == 1.0 else gov.CMD_ADAPTIVE_OFF, 0.0)], ""

    def _storage(self, p1: float, _p2: float, mode: int):
        store = self.store
        if p1 == 1.0:
            # coalesced by the store: at most one write per interval, none of an identical image
            done = store.request_save(self.transport.now_us * 1e-6, acknowledge=True)
            self.counters["eeprom_save_requests"] = store.save_requests
            self.counters["eeprom_saves_coalesced"] = store.saves_coalesced
            if done == SAVE_FAILED:
                return mavlink.MAV_RESULT_FAILED, None, "EEPROM write failed"
            return _ACCEPTED, None, ""
        if p1 == 2.0:
            if mode != modes.MODE_STOPPED:
                return _TEMP, None, f"wipe only when stopped ({_mode_name(mode)})"
            store.wipe()
            return _ACCEPTED, None, ""
        return _DENIED, None, "storage param1 must be 1 or 2"

    def _request_message(self, p1: float, _p2: float, _mode: int):
        if p1 in (mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_SYSTEM_TIME):
            self.stream.request_heartbeat()     # both go out together
            return _ACCEPTED, None, ""
        return mavlink.MAV_RESULT_UNSUPPORTED, None, "message not available"
