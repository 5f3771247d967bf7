"""A scripted pymavlink ground station, run as a SEPARATE process by the MAVLink tests.

    python tests/support/mavlink_gcs.py PORT STEPS_JSON [--key HEX] [--sysid N] [--heartbeat-timeout S]

Listens on udpin:127.0.0.1:PORT (where the firmware's udpout sends), runs the
steps in order and prints one JSON document with the result of every step.
`run_gcs` runs it from a test and returns that document.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def run_gcs(port: int, steps: list, key: bytes | None = None, sysid: int = 255, timeout: float = 90.0,
            heartbeat_timeout: float = 30.0) -> list:
    """Run the ground station in its own process; return its per-step results. ``heartbeat_timeout``:
    wall s it waits for the firmware's first heartbeat (a bench run on a loaded machine takes long to start)."""
    argv = [sys.executable, os.path.join(HERE, "mavlink_gcs.py"), str(port), json.dumps(steps),
            "--sysid", str(sysid), "--heartbeat-timeout", f"{heartbeat_timeout:g}"]
    if key is not None:
        argv += ["--key", key.hex()]
    p = subprocess.run(argv, capture_output=True, text=True, timeout=timeout,
                       env=dict(os.environ, MAVLINK20="1"))
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(p.stdout)


def _main(argv: list[str]) -> int:
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil

    port, steps = int(argv[0]), json.loads(argv[1])
    key = bytes.fromhex(argv[argv.index("--key") + 1]) if "--key" in argv else None
    sysid = int(argv[argv.index("--sysid") + 1]) if "--sysid" in argv else 255
    hb_wait = float(argv[argv.index("--heartbeat-timeout") + 1]) if "--heartbeat-timeout" in argv else 30.0
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=sysid, source_component=190)
    mav = m.mav
    texts: list[str] = []

    def recv(types, timeout, cond=None):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = m.recv_match(blocking=True, timeout=min(0.2, max(0.01, deadline - time.monotonic())))
            if msg is None:
                continue
            t = msg.get_type()
            if t == "STATUSTEXT":
                texts.append(msg.text)
            if t in types and (cond is None or cond(msg)):
                return msg
        return None

    hb = recv(("HEARTBEAT",), hb_wait)
    if hb is None:
        print(json.dumps([{"error": "no heartbeat"}]))
        return 0
    target = hb.get_srcSystem()
    if key is not None:
        m.setup_signing(key, sign_outgoing=True)
    out = []
    for st in steps:
        op = st["op"]
        r: dict = {"op": op}
        if op == "list":
            mav.param_request_list_send(target, 1)
            got = {}
            count = None
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline:
                msg = recv(("PARAM_VALUE",), 1.0)
                if msg is None:
                    if count is not None:
                        for i in range(count):
                            if i not in got:
                                mav.param_request_read_send(target, 1, b"", i)
                    continue
                count = msg.param_count
                got[msg.param_index] = (msg.param_id, msg.param_value, msg.param_type, msg.param_count)
                if len(got) == count:
                    break
            r["count"] = count
            r["params"] = {str(i): v for i, v in got.items()}
        elif op in ("set", "read"):
            name = st.get("name", "")
            if op == "set":
                value = float(st["value"]) if not isinstance(st["value"], str) else float(st["value"])
                tsys = st.get("target_system", target)
                mav.param_set_send(tsys, 1, name.encode(), value, st.get("type", 9))
            else:
                mav.param_request_read_send(target, 1, name.encode(), st.get("index", -1))
            want = name if name else None
            msg = recv(("PARAM_VALUE",), st.get("timeout", 3.0),
                       (lambda x: x.param_id == want) if want else
                       (lambda x: x.param_index == st.get("index")))
            r["value"] = None if msg is None else [msg.param_id, msg.param_value, msg.param_type,
                                                   msg.param_count, msg.param_index]
        elif op == "cmd":
            p = [float(x) for x in st.get("params", [0] * 7)] + [0.0] * 7
            mav.command_long_send(st.get("target_system", target), 1, st["command"], 0, *p[:7])
            msg = recv(("COMMAND_ACK",), st.get("timeout", 3.0), lambda x: x.command == st["command"])
            r["result"] = None if msg is None else msg.result
        elif op == "raw":
            m.write(bytes.fromhex(st["hex"]))
        elif op == "wait_text":
            deadline = time.monotonic() + st.get("timeout", 10.0)
            found = None
            while time.monotonic() < deadline and found is None:
                found = next((t for t in texts if st["contains"] in t), None)
                if found is None:
                    recv(("STATUSTEXT",), 0.2)
            r["text"] = found
        elif op == "wait_field":   # the first message of a type with a field equal to a value
            msg = recv((st["type"],), st.get("timeout", 10.0), lambda x: getattr(x, st["field"]) == st["value"])
            r["message"] = None if msg is None else {k: v for k, v in msg.to_dict().items()
                                                     if not isinstance(v, (bytes, bytearray))}
        elif op == "wait_value":   # NAMED_VALUE_FLOAT name above a threshold
            msg = recv(("NAMED_VALUE_FLOAT",), st.get("timeout", 20.0),
                       lambda x: x.name == st["name"] and x.value > st["above"])
            r["value"] = None if msg is None else msg.value
        elif op == "collect":
            seen: dict = {}
            deadline = time.monotonic() + st.get("seconds", 2.0)
            while time.monotonic() < deadline:
                msg = recv(tuple(st["types"]), deadline - time.monotonic())
                if msg is not None:
                    d = msg.to_dict()
                    d = {k: (v if not isinstance(v, float) or math.isfinite(v) else None) for k, v in d.items()
                         if not isinstance(v, (bytes, bytearray))}
                    seen.setdefault(msg.get_type(), []).append(d)
            r["seen"] = {k: v[-40:] for k, v in seen.items()}   # > one telemetry set (21 names)
            r["counts"] = {k: len(v) for k, v in seen.items()}
        elif op == "sleep":
            recv((), st["seconds"])
        out.append(r)
    recv((), 0.3)
    out.append({"op": "texts", "texts": texts})
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
