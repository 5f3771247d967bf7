"""The firmware's golden frames: a closed-loop run of the Python firmware, as C arrays for the target.

    python -m tests.golden.app_vectors            (``make golden``: record, then write the header)
    python -m tests.golden.app_vectors --header   (only the header, from the checked-in recording)

Recording: ``hil-bench run tests/golden/app_loop.toml`` (lockstep, the Python
firmware, as fast as the plant answers) and the firmware's own bus log
(``bus.blf``: every frame it received and sent, in the order it handled
them) and the parameter values it ran on (``params.parm``).  Kept as
``app_loop.json.gz``: the period, the tick count, the parameter values'
EEPROM image (``eeprom.encode`` of every parameter: the C boots from it
through ``nv_read``) and the frames ``[direction, id, data hex]``.  Lockstep
runs are repeatable bit for bit, so re-recording gives the same frames, but
for how many of the I/O node's heartbeats fall in the run (the node sends
them on its wall clock; tests/test_mcu_app.py, e2e).

Header (``c/app_loop.h``, types in ``governor_fw/c/mcu/app_types.h``), what
the replay board (``governor_fw/c/mcu/app_runner.c``) needs:

* ``ga_rx`` and ``ga_rx_group``: the received frames, grouped by the SYNC
  they answer: group 0 came before SYNC(0) (the boot's peer wait), group
  j + 1 after SYNC(j) went out (the board hands a group to the receive
  entry once the firmware sent that SYNC, from its ``wait_wake``);
* ``ga_tx`` and ``ga_tx_seg``: the sent frames by the call that sends them:
  segment 0 the boot, 1 + k the cycle of tick k (SYNC(k + 1) is sent ahead,
  in cycle k: app.py ``_sync_ahead``; the background's heartbeat follows it),
  the last one the shutdown (the "stopped" heartbeat);
* ``ga_image``: the parameter image.

A test (tests/test_mcu_app.py) checks that the header is what this module
makes of the recording.
"""

from __future__ import annotations

import argparse
import gzip
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SCENARIO = HERE / "app_loop.toml"
# build -> (how the bench runs the firmware that is recorded, recording, header, what sent the frames).
# double: the Python firmware (the C double build is bit-identical with it); float32: the C firmware's
# float32 build through the ctypes core (--core c --c-build float32), whose frames no Python model
# computes: the target's float32 must send what the host's float32 sent (IEEE-754 binary32 both, no
# contraction; PORTING.md "The float32 build").
BUILDS = {
    "double": ((), "app_loop.json.gz", "app_loop.h", "the Python firmware"),
    "float32": (("--core", "c", "--c-build", "float32"), "app_loop_float32.json.gz", "app_loop_float32.h",
                "the C firmware's float32 build, ctypes core"),
}


def recording_path(build: str = "double") -> Path:
    return HERE / BUILDS[build][1]


def header_path(build: str = "double") -> Path:
    return HERE / "c" / BUILDS[build][2]
FORMAT = "governor-app-golden/1"

ID_SYNC, ID_RPDO1, ID_HB_FW = 0x080, 0x202, 0x701
NMT_STOPPED = 0x04


def params_image(parm: Path) -> bytes:
    """EEPROM image of every parameter's value as the firmware booted with ``parm`` (store values are
    float32-exact, so the image gives the C the same values)."""
    from governor_fw.params import eeprom
    from governor_fw.params.store import ParamStore
    from governor_fw.params.table import FLOAT, PARAMS, TABLE_VERSION

    store = ParamStore.boot(None, str(parm))
    records = [(d.name, eeprom.MAV_REAL32 if d.ptype == FLOAT else eeprom.MAV_INT32, store.values[i])
               for i, d in enumerate(PARAMS)]
    return eeprom.encode(records, TABLE_VERSION, 1)


def record(scenario: Path = SCENARIO, build: str = "double") -> dict:
    """Run the scenario on the bench (lockstep; the firmware of ``build``: BUILDS) and return the
    recording."""
    import can

    from hil.scenario import load_scenario

    sc = load_scenario(scenario)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        res = subprocess.run([str(Path(sys.executable).parent / "hil-bench"), "run", str(scenario),
                              "--out", str(out), "--force", *BUILDS[build][0]], capture_output=True, text=True)
        if not (out / "bus.blf").exists():
            raise RuntimeError(f"hil-bench run failed ({res.returncode}):\n{res.stdout}{res.stderr}")
        frames = [["rx" if m.is_rx else "tx", m.arbitration_id, bytes(m.data).hex()]
                  for m in can.BLFReader(str(out / "bus.blf")) if not m.is_error_frame]
        image = params_image(out / "params.parm")
    ticks = sum(1 for d, i, _ in frames if d == "tx" and i == ID_RPDO1)
    return {"format": FORMAT, "build": build, "scenario": str(scenario.relative_to(ROOT)), "period": sc.period,
            "ticks": ticks, "image": image.hex(), "frames": frames}


def write_recording(doc: dict, path: Path | None = None) -> None:
    path = recording_path(doc.get("build", "double")) if path is None else path
    text = json.dumps(doc, indent=0, separators=(",", ":")) + "\n"
    path.write_bytes(gzip.compress(text.encode(), mtime=0))


def read_recording(path: Path | None = None, build: str = "double") -> dict:
    return json.loads(gzip.decompress((recording_path(build) if path is None else path).read_bytes()))


def groups(doc: dict) -> tuple[list, list[int], list, list[int]]:
    """(rx frames, rx group starts, tx frames, tx segment starts), each start list ending with the total.
    Frames are (id, bytes)."""
    rx, rx_start, tx, tx_start = [], [0], [], [0]
    syncs = rpdo1 = 0
    for d, can_id, data in doc["frames"]:
        frame = (can_id, bytes.fromhex(data))
        if d == "rx":
            rx.append(frame)
            continue
        if can_id == ID_SYNC:
            rx_start.append(len(rx))        # what follows answers this SYNC
            syncs += 1
            if syncs == 1:
                tx_start.append(len(tx))    # SYNC(0): the first cycle's
        elif can_id == ID_RPDO1:
            rpdo1 += 1
            if rpdo1 > 1:
                tx_start.append(len(tx))    # RPDO1(k), k > 0: cycle k's first frame
        elif can_id == ID_HB_FW and frame[1] == bytes([NMT_STOPPED]):
            tx_start.append(len(tx))        # the shutdown
        tx.append(frame)
    rx_start.append(len(rx))
    tx_start.append(len(tx))
    if syncs != doc["ticks"] or len(tx_start) != doc["ticks"] + 3:
        raise ValueError(f"recording: {syncs} SYNC, {len(tx_start) - 3} cycles, {doc['ticks']} ticks")
    return rx, rx_start, tx, tx_start


def flip_bit(doc: dict, tick: int, byte: int = 3, bit: int = 0) -> tuple[dict, bytes]:
    """A copy of the recording whose RPDO1 of ``tick`` has one payload bit flipped (a check that the
    replay fails), and that frame's corrupted payload."""
    doc = json.loads(json.dumps(doc))
    _, _, tx, tx_start = groups(doc)
    target = next(i for i in range(tx_start[1 + tick], tx_start[2 + tick]) if tx[i][0] == ID_RPDO1)
    sent = [f for f in doc["frames"] if f[0] == "tx"]
    data = bytearray.fromhex(sent[target][2])
    data[byte] ^= 1 << bit
    sent[target][2] = data.hex()
    return doc, bytes(data)


def _frames(name: str, frames: list) -> list[str]:
    out = [f"static const ga_frame_t {name}[] = {{"]
    for can_id, data in frames:
        body = ", ".join(f"0x{b:02x}u" for b in data) or "0u"
        out.append(f"    {{0x{can_id:03x}u, {len(data)}u, {{{body}}}}},")
    return out + ["};"]


def _indices(name: str, values: list[int]) -> list[str]:
    out = [f"static const uint32_t {name}[] = {{"]
    for i in range(0, len(values), 12):
        out.append("    " + " ".join(f"{v}u," for v in values[i:i + 12]))
    return out + ["};"]


def header_text(doc: dict) -> str:
    build = doc.get("build", "double")
    rx, rx_start, tx, tx_start = groups(doc)
    image = bytes.fromhex(doc["image"])
    lines = [
        f"/* Generated from tests/golden/{recording_path(build).name} ({doc['scenario']}, {BUILDS[build][3]},"
        " in lockstep) by `make golden` (tests/golden/app_vectors.py): do not edit. */",
        "#ifndef GA_APP_LOOP_H",
        "#define GA_APP_LOOP_H",
        "",
        '#include "app_types.h"',
        "",
        f"#define GA_PERIOD GFW_R({float(doc['period']).hex()})   /* s, {doc['period']!r}, in the build's real type */",
        f"#define GA_TICKS {doc['ticks']}u",
        f"#define GA_N_RX {len(rx)}u",
        f"#define GA_N_TX {len(tx)}u",
        f"#define GA_IMAGE_LEN {len(image)}u",
        "",
        "/* the parameter image nv_read gives (eeprom.py format) */",
        "static const uint8_t ga_image[] = {",
        *("    " + " ".join(f"0x{b:02x}u," for b in image[i:i + 16]) for i in range(0, len(image), 16)),
        "};",
        "",
        "/* received frames; group g (0: before SYNC(0); j + 1: after SYNC(j)) is ga_rx[ga_rx_group[g] .. ga_rx_group[g + 1] - 1] */",
        *_frames("ga_rx", rx),
        *_indices("ga_rx_group", rx_start),
        "",
        "/* sent frames; segment s (0: boot; 1 + k: cycle k; GA_TICKS + 1: shutdown) is ga_tx[ga_tx_seg[s] .. ga_tx_seg[s + 1] - 1] */",
        *_frames("ga_tx", tx),
        *_indices("ga_tx_seg", tx_start),
        "",
        "#endif /* GA_APP_LOOP_H */",
    ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--header", action="store_true", help="only the header, from the checked-in recording")
    ap.add_argument("--build", choices=[*BUILDS, "all"], default="all", help="which build's frames (default: all)")
    ns = ap.parse_args(argv)
    for build in BUILDS if ns.build == "all" else [ns.build]:
        if not ns.header:
            write_recording(record(build=build))
        doc = read_recording(build=build)
        header_path(build).write_text(header_text(doc))
        rx, _, tx, _ = groups(doc)
        print(f"{header_path(build).relative_to(ROOT)}: {doc['ticks']} ticks, {len(rx)} frames received, {len(tx)} sent")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
