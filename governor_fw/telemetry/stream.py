"""The link's periodic messages: HEARTBEAT and SYSTEM_TIME at 1 Hz of firmware time, telemetry at
``TLM_RATE_HZ`` as NAMED_VALUE_FLOAT and/or DEBUG_FLOAT_ARRAY "gov" (``TLM_FORMAT``)
(docs/MAVLINK.md, "Endpoint")."""

from __future__ import annotations

import math
import os

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402  (after MAVLINK20)

from governor_fw.control import governor as gov  # noqa: E402
from governor_fw.control import modes  # noqa: E402
from governor_fw.hal import faults as hal_faults  # noqa: E402
from governor_fw.telemetry.counters import dropped  # noqa: E402

__all__ = ["Stream", "DFA_FIELDS", "DFA_ARRAY_ID", "CRITICAL_FW_FAULTS"]

# DEBUG_FLOAT_ARRAY "gov" (array_id 1) layout; NAMED_VALUE_FLOAT uses the same names
DFA_FIELDS = ("speed", "grid_freq", "gate", "gate_cmd", "blade", "blade_cmd", "power", "head",
              "error", "mode", "faults", "fw_faults", "freq_sp", "power_sp", "open_lim", "kp", "ti", "td",
              "tick", "rx_drop", "tx_drop")
DFA_ARRAY_ID = 1
_DFA_LEN = 58              # DEBUG_FLOAT_ARRAY.data
_FLOAT32_MAX = 3.0e38      # what an infinite value is sent as
HEARTBEAT_PERIOD_S = 1.0   # firmware time
# firmware faults that make the system CRITICAL: the latched ones, and the parameter store's
# (PARAMS_FAULT: a corrupt or refused EEPROM image, the unit runs on values nobody set; latched
# in the store until a fault reset or the operator's save, docs/MAVLINK.md "EEPROM faults")
CRITICAL_FW_FAULTS = hal_faults.LATCHED | hal_faults.PARAMS_FAULT

# TLM_FORMAT
FORMAT_NAMED = 0           # NAMED_VALUE_FLOAT only
FORMAT_ARRAY = 1           # DEBUG_FLOAT_ARRAY only
FORMAT_BOTH = 2


class Stream:
    """Schedule (firmware time, s) and the preallocated DEBUG_FLOAT_ARRAY buffer."""

    __slots__ = ("transport", "_next_hb", "_next_tlm", "_tlm_period", "_fmt", "_dfa", "_nvf_names")

    def __init__(self, transport) -> None:
        self.transport = transport
        self._next_hb = 0.0
        self._next_tlm = 0.0
        self._tlm_period = math.inf
        self._fmt = FORMAT_BOTH
        self._dfa = [0.0] * _DFA_LEN
        self._nvf_names = tuple(n.encode("ascii") for n in DFA_FIELDS)

    def configure(self, store) -> None:
        """TLM_RATE_HZ (0 = off) and TLM_FORMAT from the store; the next pass sends telemetry."""
        rate = float(store.get("TLM_RATE_HZ"))
        self._tlm_period = 1.0 / rate if rate > 0.0 else math.inf
        self._fmt = int(store.get("TLM_FORMAT"))
        self._next_tlm = 0.0

    def request_heartbeat(self) -> None:
        """HEARTBEAT and SYSTEM_TIME at the next pass (MAV_CMD_REQUEST_MESSAGE)."""
        self._next_hb = 0.0

    def heartbeat(self, snapshot):
        """HEARTBEAT of this state: custom_mode = governor mode, system_status from mode and faults."""
        if snapshot is None:
            status, mode = mavlink.MAV_STATE_BOOT, 0
        else:
            mode = snapshot.outputs.mode
            faults = snapshot.outputs.faults
            fw = snapshot.faults
            if mode == modes.MODE_EMERGENCY_STOP or fw & hal_faults.ESD_LATCHED or snapshot.outputs.emergency_shutdown:
                status = mavlink.MAV_STATE_EMERGENCY
            elif faults & gov.GOVERNOR_FAULT_MASK or snapshot.outputs.governor_fault or fw & CRITICAL_FW_FAULTS:
                status = mavlink.MAV_STATE_CRITICAL
            elif mode == modes.MODE_STOPPED:
                status = mavlink.MAV_STATE_STANDBY
            else:
                status = mavlink.MAV_STATE_ACTIVE
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if mode not in (modes.MODE_STOPPED, modes.MODE_EMERGENCY_STOP):
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if snapshot is not None and snapshot.outputs.ident_test:
            base |= mavlink.MAV_MODE_FLAG_TEST_ENABLED    # identification test (PRBS) running
        return self.transport.mav.heartbeat_encode(mavlink.MAV_TYPE_GENERIC, mavlink.MAV_AUTOPILOT_GENERIC, base,
                                                   mode, status)

    def service(self, now: float, snapshot) -> None:
        """Send what is due at firmware time ``now`` (s); a late pass does not send a burst."""
        t = self.transport
        if now >= self._next_hb:
            self._next_hb = now + HEARTBEAT_PERIOD_S if now - self._next_hb > HEARTBEAT_PERIOD_S \
                else self._next_hb + HEARTBEAT_PERIOD_S
            t.send(self.heartbeat(snapshot))
            t.send(t.mav.system_time_encode(t.now_us, (t.now_us // 1000) & 0xFFFFFFFF))
        if snapshot is not None and now >= self._next_tlm:
            self._next_tlm = now + self._tlm_period if now - self._next_tlm > self._tlm_period \
                else self._next_tlm + self._tlm_period
            self._telemetry(snapshot)

    def _telemetry(self, s) -> None:
        i, o = s.inputs, s.outputs
        t = self.transport
        v = self._dfa
        v[0], v[1], v[2], v[3] = o.speed, i.grid_freq, i.gate, o.gate_cmd
        v[4], v[5], v[6], v[7] = i.blade, o.blade_cmd, i.power, i.head
        v[8], v[9], v[10], v[11] = o.error, float(o.mode), float(o.faults), float(s.faults)
        v[12], v[13], v[14], v[15] = o.freq_setpoint, o.power_setpoint, o.opening_limit, o.kp
        v[16], v[17], v[18] = o.ti, o.td, float(s.k)
        rx_drop, tx_drop = dropped(t.counters)
        v[19], v[20] = float(rx_drop), float(tx_drop)
        for n in range(len(DFA_FIELDS)):
            x = v[n]
            if x != x or x in (math.inf, -math.inf):
                v[n] = 0.0 if x != x else (_FLOAT32_MAX if x > 0 else -_FLOAT32_MAX)
        t_ms = (t.now_us // 1000) & 0xFFFFFFFF
        if self._fmt in (FORMAT_ARRAY, FORMAT_BOTH):
            t.send(t.mav.debug_float_array_encode(t.now_us, b"gov", DFA_ARRAY_ID, v))
        if self._fmt in (FORMAT_NAMED, FORMAT_BOTH):
            for n, name in enumerate(self._nvf_names):
                if not t.send(t.mav.named_value_float_encode(t_ms, name, v[n])):
                    break
