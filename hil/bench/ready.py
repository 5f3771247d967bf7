"""The readiness wait of a bench run: a receive-only listener on the bus that blocks until a
node's heartbeat (plant 0x702, or an external controller's 0x701) says it is up, so the firmware
is started only once SYNC(0) cannot be lost. DESIGN.md "CAN bus" (start-up, receive filters)."""
from __future__ import annotations

import subprocess
import time

from hil import bus_names, netns
from hil.bench.errors import RunError

READY_TIMEOUT = 20.0  # s of wall time for the plant node's first heartbeat (--ready-timeout)


def _heartbeats():
    """{node name: (frame id, decoder, {NMT state: name} of a ready node)} of both heartbeats, from
    the DBC (the single source of truth); a "stopped" node is not ready."""
    db = bus_names.database()
    out = {}
    for name, msg in (("plant", "IO_Heartbeat"), ("firmware", "FW_Heartbeat")):
        ready = {code: state for code, state in bus_names.nmt_states(msg).items() if state != "stopped"}
        out[name] = (db.get_message_by_name(msg).frame_id, db.get_message_by_name(msg), ready)
    return out


class NodeListener:
    """A receive-only bus handle of the bench, opened before the plant node starts (so its
    boot-up heartbeat is heard), inside the run's namespace for udp_multicast; its receive
    filter passes the two heartbeats only."""

    def __init__(self, bus_spec: str, ns) -> None:
        self._hb = _heartbeats()
        filters = [{"can_id": fid, "can_mask": 0x7FF, "extended": False} for fid, _, _ in self._hb.values()]
        try:
            if ns is not None:
                with ns.inside():
                    self.bus = netns.open_bus(bus_spec, filters)
            else:
                self.bus = netns.open_bus(bus_spec, filters)
        except (OSError, ValueError) as exc:
            raise RunError(f"the bench cannot listen on bus {bus_spec} for the heartbeats: {exc}") from exc

    def wait_ready(self, proc: subprocess.Popen, timeout: float, node: str = "plant") -> tuple[str, float]:
        """Block until ``node``'s heartbeat ("plant": the I/O node, "firmware": an external
        controller) says boot-up / pre-operational / operational; ``timeout`` in wall s.

        Returns (NMT state name, wall s waited); RunError when the plant process exits first or on timeout."""
        frame_id, decoder, ready = self._hb[node]
        t0 = time.monotonic()
        while True:
            waited = time.monotonic() - t0
            if proc.poll() is not None:
                whose = "its first heartbeat" if node == "plant" else "the external controller's heartbeat"
                raise RunError(f"the plant process exited with code {proc.returncode} before {whose}; see plant.log")
            if waited > timeout:
                if node == "plant":
                    raise RunError(f"the plant node sent no heartbeat (0x{frame_id:03X}) within {timeout:g} s "
                                   "of wall time: the firmware was not started; see plant.log "
                                   "(a slow machine may need a longer --ready-timeout)")
                raise RunError(f"no heartbeat (0x{frame_id:03X}) from the external controller within {timeout:g} s "
                               "of wall time: is it running on this bus? (--ready-timeout)")
            frame = self.bus.recv(timeout=0.05)
            if frame is None or frame.arbitration_id != frame_id or frame.is_remote_frame:
                continue
            try:
                state = int(decoder.decode(frame.data, decode_choices=False)["NmtState"])
            except Exception:  # a malformed heartbeat is not a ready node
                continue
            if state in ready:
                return ready[state], waited

    def close(self) -> None:
        self.bus.shutdown()
