"""Fuzzing of every decoder (issue 17): CAN frames against the DBC (the firmware's receive ISR
and the plant node's receive path), the MAVLink link's handlers (datagrams through its real
socket), and the file loaders (scenario, plant, .parm, the simulate input CSV, trace CSV,
run.json).

Each decoder gets ``FUZZ_CASES`` cases (default 100: the fast seeded subset of ``make test``,
a few seconds); ``make fuzz`` runs ``FUZZ_CASES=100000`` per decoder and prints, per decoder,
the cases run and the crashes (always 0: a crash fails the test). Hypothesis drives every case
(derandomized: seeded from the test, no example database, so a run is repeatable) with one
integer, the seed of a ``random.Random`` that builds the case: hypothesis's own per-draw cost
(~0.3 ms) would otherwise make 100,000 structured cases per decoder take hours; a failing case
is reported, and reproduced, by its seed.

What a crash is, per decoder: any exception but the decoder's own documented error (the CAN
and MAVLink paths have none: they count and drop), an ISR fault counted by the interrupt
controller, a value taken from a frame that disagrees with the DBC's decoding of it, a queue or
a parameter outside its bounds.
"""
from __future__ import annotations

import functools
import json
import math
import os
import random
import socket
import tomllib
from pathlib import Path

import can
import cantools
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
DB = cantools.database.load_file(str(ROOT / "configs" / "governor.dbc"))
FUZZ_CASES = int(os.environ.get("FUZZ_CASES", "100"))
FUZZ = settings(max_examples=FUZZ_CASES, derandomize=True, database=None, deadline=None,
                suppress_health_check=list(HealthCheck), phases=(Phase.explicit, Phase.generate, Phase.shrink))
COUNTS: dict[str, int] = {}
SCRATCH = Path("/dev/shm") if os.access("/dev/shm", os.W_OK) else None


SEEDS = st.integers(0, 2**63 - 1)
STARTED: dict[str, int] = {}


def fuzz_case(name: str):
    """Count the cases of decoder ``name``: started, and completed without a crash."""
    def deco(f):
        @functools.wraps(f)
        def case(*args, **kwargs):
            STARTED[name] = STARTED.get(name, 0) + 1
            f(*args, **kwargs)
            COUNTS[name] = COUNTS.get(name, 0) + 1
        return case
    return deco


@pytest.fixture(scope="module", autouse=True)
def _report():
    yield
    rows = [(name, STARTED[name], STARTED[name] - COUNTS.get(name, 0)) for name in sorted(STARTED)]
    print("\n" + "\n".join(f"fuzz {name}: {n} cases, {bad} crashes" for name, n, bad in rows))
    out = os.environ.get("FUZZ_REPORT")
    if out:
        with open(out, "a", encoding="utf-8") as f:
            for name, n, bad in rows:
                f.write(json.dumps({"decoder": name, "cases": n, "crashes": bad}) + "\n")


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """Where the loader cases are written (tmpfs when there is one: 100,000 files per decoder)."""
    if SCRATCH is not None:
        d = SCRATCH / f"fuzz-{os.getpid()}"
        d.mkdir(exist_ok=True)
        yield d
        for p in d.iterdir():
            p.unlink()
        d.rmdir()
    else:
        yield tmp_path_factory.mktemp("fuzz")


# -- CAN frames ------------------------------------------------------------------------------
DBC_IDS = [m.frame_id for m in DB.messages]


def gen_frame(r: random.Random) -> can.Message:
    """One CAN frame: mostly the DBC's identifiers, right or wrong length, any bytes; now and
    then another or an extended identifier, a remote, error or CAN FD frame."""
    kind = r.randrange(10)
    can_id = r.choice(DBC_IDS) if kind < 7 else r.randrange(0x800)
    extended = kind == 9 or r.randrange(31) == 0
    if extended:
        can_id = r.randrange(0x20000000)
    m = DB.get_message_by_frame_id(can_id) if can_id in DBC_IDS else None
    if m is not None and r.randrange(2):
        data = r.randbytes(m.length)
    else:
        data = r.randbytes(r.randrange(9))
    special = r.randrange(41)
    if special == 0:
        return can.Message(arbitration_id=can_id, is_extended_id=extended, is_remote_frame=True,
                           dlc=r.randrange(9), check=False)
    if special == 1:
        return can.Message(is_error_frame=True, data=data, check=False)
    if special == 2:
        return can.Message(arbitration_id=can_id, is_extended_id=extended, is_fd=True,
                           data=r.randbytes(r.randrange(65)), check=False)
    return can.Message(arbitration_id=can_id, is_extended_id=extended, data=data, check=False)


def gen_frames(r: random.Random, k: int | None = None) -> list[can.Message]:
    """Up to 12 frames; with ``k``, TPDO tags are often k or k - 1 (so frames get accepted)."""
    out = []
    for _ in range(r.randrange(13)):
        msg = gen_frame(r)
        if k is not None and len(msg.data) >= 2 and not msg.is_error_frame and r.randrange(2):
            tag = (k - r.randrange(2)) & 0xFFFF
            msg.data[0:2] = tag.to_bytes(2, "little")
        out.append(msg)
    return out


class _NoBus(can.BusABC):
    """A bus that is never read (frames are handed to the ISR directly) and takes every send."""

    def __init__(self):
        super().__init__(channel="fuzz")
        self.sent = 0

    def send(self, msg, timeout=None):
        self.sent += 1

    def _recv_internal(self, timeout):
        return None, False


def _raw(m, data) -> dict:
    return m.decode(bytes(data), decode_choices=False, scaling=False)


@pytest.fixture(scope="module")
def fw_rx():
    from governor_fw.hal import codec
    from governor_fw.hal.can_controller import CanController
    from governor_fw.hal.inputs import InputImage
    from governor_fw.kernel import IRQ_CAN_RX, Clock, InterruptController
    pic = InterruptController()
    clock = Clock(0.02)
    inp = InputImage(pic, clock, 5.0, 5.0)
    ctrl = CanController(_NoBus(), pic, clock, codec.FW_TX_IDS)
    ctrl.set_handlers(inp.handlers(), inp.bad_length)
    ctrl.on_own = inp.own_frame
    ctrl.start(threaded=False)
    yield pic, inp, ctrl, IRQ_CAN_RX
    ctrl.shutdown()


@FUZZ
@given(seed=SEEDS)
@fuzz_case("can_firmware_rx")
def test_fuzz_firmware_can_receive_against_the_dbc(fw_rx, seed):
    """Any frames into the firmware's receive ISR within a window of tick k: no ISR fault, and
    every value latched is the DBC's decoding of the first right-length frame tagged k."""
    from governor_fw.hal import codec
    from governor_fw.hal.inputs import PDO1, PDO2, PDO3, PDO4
    r = random.Random(seed)
    k = r.randrange(2**32)
    frames = gen_frames(r, k)
    pic, inp, ctrl, irq = fw_rx
    faults0 = pic.stats(irq)[3]
    inp.open_window(k)
    bits = {codec.ID_TPDO1: PDO1, codec.ID_TPDO2: PDO2, codec.ID_TPDO3: PDO3, codec.ID_TPDO4: PDO4}
    expect: dict[int, dict] = {}
    for msg in frames:
        pic.request(irq, msg)
        i = msg.arbitration_id
        if i in bits and not (msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame or msg.is_fd) \
                and len(msg.data) == DB.get_message_by_frame_id(i).length and i not in expect:
            d = _raw(DB.get_message_by_frame_id(i), msg.data)
            if d["Tick"] == k & 0xFFFF:
                expect[i] = d
    front, _fault = inp.latch()
    assert pic.stats(irq)[3] == faults0, pic.stats(irq)
    assert front.present == sum(bits[i] for i in expect)
    if codec.ID_TPDO1 in expect:
        d = expect[codec.ID_TPDO1]
        assert (front.gate, front.blade, front.power) == (d["GateStroke"], d["BladeStroke"], d["ActivePower"])
    if codec.ID_TPDO2 in expect:
        d = expect[codec.ID_TPDO2]
        assert (front.unit_count, front.head) == (d["UnitFreqCount"], d["Head"])
    if codec.ID_TPDO3 in expect:
        d = expect[codec.ID_TPDO3]
        di = (d["GenBreakerClosed"] | d["FieldBreakerClosed"] << 1 | d["StartRequest"] << 2 | d["StopRequest"] << 3
              | d["EstopRequest"] << 4 | d["ServoLockReleased"] << 5 | d["ControlModeRequest"] << 6)
        assert (front.grid_count, front.di, front.di2 & 1) == (d["GridFreqCount"], di, d["EstopReset"])
    if codec.ID_TPDO4 in expect:
        d = expect[codec.ID_TPDO4]
        assert (front.power_sp, front.freq_sp) == (d["PowerSetpoint"], d["FreqSetpoint"])


@FUZZ
@given(seed=SEEDS)
@fuzz_case("can_firmware_tx")
def test_fuzz_firmware_frame_encoders_against_the_dbc(seed):
    from governor_fw.hal import codec
    r = random.Random(seed)
    tick, gate, blade = r.randrange(2**32), r.randrange(2**16), r.randrange(2**16)
    do, mode, faults, state = r.randrange(256), r.randrange(256), r.randrange(2**32), r.randrange(256)
    b = bytearray(8)
    codec.pack_rpdo1(b, tick, gate, blade)
    d = _raw(DB.get_message_by_frame_id(codec.ID_RPDO1), b[:6])
    assert (d["Tick"], d["GateCmd"], d["BladeCmd"]) == (tick & 0xFFFF, gate, blade)
    codec.pack_rpdo2(b, tick, do, mode, faults)
    d = _raw(DB.get_message_by_frame_id(codec.ID_RPDO2), b)
    assert (d["Tick"], d["GovernorMode"], d["FaultMask"]) == (tick & 0xFFFF, mode, faults)
    assert d["EmergencyShutdown"] == do & 1 and d["SyncPermit"] == (do >> 5) & 1
    codec.pack_sync(b, tick)
    assert _raw(DB.get_message_by_frame_id(codec.ID_SYNC), b[:4])["SyncTick"] == tick
    codec.pack_heartbeat(b, state)
    assert _raw(DB.get_message_by_frame_id(codec.ID_HB_FW), b[:1])["NmtState"] == state


@pytest.fixture(scope="module")
def plant_node():
    from hil import node as node_mod
    from hil.plant import load_plant
    args = node_mod.build_parser().parse_args(["--plant", str(ROOT / "configs/plants/francis_medium_head.toml"),
                                               "--bus", "virtual:fuzz-node", "--initial", "no_load"])
    settings = node_mod.NodeSettings.from_args(args, None)
    plant = load_plant(Path(settings.plant))
    plant.reset(settings.initial)
    bus = _NoBus()
    node = node_mod.PlantNode(settings, plant, plant.config, DB, None, bus, None, None)
    yield node
    bus.shutdown()


@FUZZ
@given(seed=SEEDS)
@fuzz_case("can_plant_node_rx")
def test_fuzz_plant_node_can_receive(plant_node, seed):
    """Any frames into the plant node's receive path: nothing raises; plant time moves only on
    a SYNC it takes (one period per tick taken, never a refused jump)."""
    node = plant_node
    r = random.Random(seed)
    frames = gen_frames(r, node.k if node.k is not None and r.randrange(2) else None)
    if node.k is not None and r.randrange(3) == 0:     # the next SYNC, or a jump
        k = node.k + r.choice((1, 1, 1, 2, 0, 9, 5000, -node.k))
        frames.insert(r.randrange(len(frames) + 1), can.Message(
            arbitration_id=0x080, is_extended_id=False, data=(k & 0xFFFFFFFF).to_bytes(4, "little")))
    for msg in frames:
        before = node.k
        t_before = node.t_ticks
        node.on_message(msg)
        if before is not None:
            assert node.k is not None and 0 <= node.t_ticks - t_before <= 8 + 1
        assert node.fatal is None
        assert math.isfinite(node.gate_cmd) and math.isfinite(node.blade_cmd)


# -- MAVLink ---------------------------------------------------------------------------------
os.environ.setdefault("MAVLINK20", "1")


@pytest.fixture(scope="module")
def link_rig(tmp_path_factory):
    from pymavlink.dialects.v20 import common as mavlink
    from governor_fw.control.governor import GovernorInputs, GovernorLaw, GovernorOutputs
    from governor_fw.kernel import Mailbox
    from governor_fw.params import ParamStore
    from governor_fw.params.boot import boot_config
    from governor_fw.params.mapping import validator
    from governor_fw.telemetry.link import FirmwareSnapshot, MavlinkLink
    d = SCRATCH or tmp_path_factory.mktemp("fuzz-link")
    ee = Path(d) / f"fuzz-ee-{os.getpid()}.bin"
    store = ParamStore.boot(str(ee), str(ROOT / "configs/params/default.parm"))
    law = GovernorLaw(boot_config(store, 0.02)[0])
    mailbox = Mailbox(8)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    store.validator = validator(law.config.period)      # as the firmware does at init
    link = MavlinkLink(store, f"udpin:127.0.0.1:{port}", post_command=mailbox.post)
    snap = FirmwareSnapshot(GovernorInputs(), GovernorOutputs())
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.setblocking(False)
    rig = {"link": link, "store": store, "mailbox": mailbox, "snap": snap, "gcs": gcs, "port": port, "now": 0.0,
           "mav": mavlink, "enc": mavlink.MAVLink(None, srcSystem=255, srcComponent=190)}
    yield rig
    link.close()
    gcs.close()
    for p in (ee, Path(str(ee) + ".bad"), Path(str(ee) + ".tmp")):
        if p.exists():
            p.unlink()


NAMES = None


def _param_names():
    global NAMES
    if NAMES is None:
        from governor_fw.params.table import PARAMS
        NAMES = [d.name for d in PARAMS]
    return NAMES


SPECIAL_FLOATS = (0.0, -0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 0.6, -1.0, 0.5, 1e-30, 1e30, 3.4e38, -3.4e38,
                  math.nan, math.inf, -math.inf)


def gen_float(r: random.Random) -> float:
    c = r.randrange(4)
    if c == 0:
        return r.choice(SPECIAL_FLOATS)
    if c == 1:
        return struct_f32(r.randbytes(4))
    return r.uniform(-100.0, 100.0) if c == 2 else float(r.randrange(-5, 300))


def struct_f32(b: bytes) -> float:
    import struct
    return struct.unpack("<f", b)[0]


def gen_packet(r: random.Random, mav, enc) -> bytes:
    """One MAVLink packet of a message the link handles (any fields, wrong targets, bad types,
    NaN/inf), a heartbeat, COMMAND_INT, garbage, MAVLink 1 framing, a byte or two flipped."""
    kind = r.randrange(8)
    ts = r.choice((0, 1, 1, 1, 2, 255))
    tc = r.choice((0, 1, 1, 1, 5))
    if r.randrange(3):
        name = r.choice(_param_names()).encode("ascii")
    else:
        name = bytes(c & 0x7F for c in r.randbytes(r.randrange(17)))
    if kind == 0:
        msg = enc.param_set_encode(ts, tc, name, gen_float(r), r.randrange(13))
    elif kind == 1:
        msg = enc.param_request_read_encode(ts, tc, name, r.randrange(-3, 301))
    elif kind == 2:
        msg = enc.param_request_list_encode(ts, tc)
    elif kind in (3, 4):
        cmd = r.choice((31010, 31011, 31012, 31013, 31014, 185, 245, 512)) if r.randrange(4) else r.randrange(2**16)
        msg = enc.command_long_encode(ts, tc, cmd, r.randrange(256), *[gen_float(r) for _ in range(7)])
    elif kind == 5:
        msg = enc.heartbeat_encode(6, 8, 0, 0, 0)
    elif kind == 6:
        return r.randbytes(r.randrange(301))
    else:
        msg = enc.command_int_encode(ts, tc, 0, r.randrange(2**16), 0, 0, *[gen_float(r) for _ in range(4)],
                                     0, 0, gen_float(r))
    buf = bytearray(msg.pack(enc, force_mavlink1=r.randrange(21) == 0))
    for _ in range(r.choice((0, 0, 0, 1, 2))):
        buf[r.randrange(len(buf))] = r.randrange(256)
    return bytes(buf)


def gen_datagram(r: random.Random, mav) -> bytes:
    enc = mav.MAVLink(None, srcSystem=r.choice((255, 255, 255, 1, 7)), srcComponent=190)
    enc.seq = r.randrange(256)
    return b"".join(gen_packet(r, mav, enc) for _ in range(r.randrange(1, 7)))[:4096]


@FUZZ
@given(seed=SEEDS)
@fuzz_case("mavlink_link")
def test_fuzz_mavlink_link_handlers(link_rig, seed):
    """Datagrams of fuzzed packets (every handled message, wrong targets, bad types, NaN/inf,
    bit flips, garbage, MAVLink 1) through the link's real socket and service(): nothing raises,
    queues stay bounded, every parameter stays within its own range and the table's rules,
    every mailbox code is a known one."""
    from governor_fw.control import governor as gov
    from governor_fw.params.store import ParamStore
    from governor_fw.params.table import PARAMS
    from governor_fw.telemetry import link as tlink
    rnd = random.Random(seed)
    r = link_rig
    dgrams = [gen_datagram(rnd, r["mav"]) for _ in range(rnd.randrange(1, 4))]
    mode = rnd.randrange(9)
    link, store, snap = r["link"], r["store"], r["snap"]
    snap.outputs.mode = mode
    for data in dgrams:
        r["gcs"].sendto(data, ("127.0.0.1", r["port"]))
    for _ in range(2 + 2 * len(dgrams)):
        r["now"] += 0.02
        snap.k += 1
        link.service(r["now"], snap)
        store.service(r["now"])
    try:
        while True:
            r["gcs"].recv(65536)          # what the link answered (the kernel would drop it anyway)
    except BlockingIOError:
        pass
    assert len(link._status) <= tlink._QUEUE and len(link._replies) <= tlink._QUEUE
    assert len(link._refusals) <= tlink._REFUSAL_QUEUE
    for i, d in enumerate(PARAMS):
        checked, _ = d.check(store.values[i])
        assert checked is not None, (d.name, store.values[i])
    assert ParamStore._violations(store.values) == []
    known = {v for n, v in vars(gov).items() if n.startswith("CMD_")} | {tlink.CMD_POWER_SETPOINT,
                                                                         tlink.CMD_FREQ_SETPOINT}
    while True:
        code = r["mailbox"].fetch()
        if not code:
            break
        assert code in known, code
    if store.generation > 50:            # keep the fuzz near the defaults (a station id, a rate...)
        store.wipe()
        store.generation = 0
        link.service(r["now"], snap)


# -- file loaders ----------------------------------------------------------------------------
def _toml_scalar(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_scalar(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_scalar(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _toml(doc: dict) -> str:
    """A small TOML writer (tables, arrays of tables, inline values) for the mutated documents."""
    out: list[str] = []

    def table(prefix: str, d: dict):
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict) and not (
            isinstance(v, list) and v and all(isinstance(x, dict) for x in v))}
        if prefix:
            out.append(f"[{prefix}]")
        for k, v in scalars.items():
            out.append(f"{json.dumps(k)} = {_toml_scalar(v)}")
        for k, v in d.items():
            name = f"{prefix}.{json.dumps(k)}" if prefix else json.dumps(k)
            if isinstance(v, dict):
                table(name, v)
            elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                for x in v:
                    out.append(f"[[{name}]]")
                    for kk, vv in x.items():
                        out.append(f"{json.dumps(kk)} = {_toml_scalar(vv)}")
    table("", doc)
    return "\n".join(out) + "\n"


TOML_WORDS = ("standstill", "no_load", "start", "fault", "gate", "power", "../x.toml", "/etc/shadow", "", "%",
              "max", "ratio", "load", "estop_reset", "noise", "drop", "delay", "operating_point", "\u00e9")
TOML_KEYS = ("t", "value", "kind", "signal", "metric", "from", "to", "window", "windows", "combine", "relative",
             "extra", "T_w", "range", "action", "duration", "period", "seed", "max", "min", "unit")


def gen_toml_value(r: random.Random):
    c = r.randrange(10)
    if c == 0:
        return r.randrange(-10**20, 10**20)
    if c == 1:
        return r.choice((0, 1, -1, 2, 10**9, 10**12))
    if c in (2, 3):
        return r.choice(SPECIAL_FLOATS) if r.randrange(2) else r.uniform(-1e3, 1e3)
    if c == 4:
        return "".join(chr(r.randrange(32, 0x2FF)) for _ in range(r.randrange(12)))
    if c == 5:
        return bool(r.randrange(2))
    if c == 6:
        return [r.choice((0, 1, 2.5, -1, 1e9)) for _ in range(r.randrange(4))]
    if c == 7:
        return r.choice(({}, [], [[0, 1], [2, 3]], {"a": 1}))
    return r.choice(TOML_WORDS)


def gen_mutated_toml(r: random.Random, base: dict) -> bytes:
    """``base`` with a few values replaced, keys deleted or added (at any depth), written as
    TOML, or now and then as bytes with a few bytes changed."""
    doc = json.loads(json.dumps(base))     # deep copy (the shipped files hold only JSON types)
    for _ in range(r.randrange(1, 5)):
        node = doc
        while True:
            keys = list(node) if isinstance(node, dict) else list(range(len(node)))
            if not keys:
                break
            key = r.choice(keys)
            child = node[key]
            if isinstance(child, (dict, list)) and child and r.randrange(2):
                node = child
                continue
            what = r.randrange(6)
            if what == 0 and isinstance(node, dict):
                del node[key]
            elif what == 1 and isinstance(node, dict):
                node[r.choice(TOML_KEYS)] = gen_toml_value(r)
            else:
                node[key] = gen_toml_value(r)
            break
    raw = bytearray(_toml(doc).encode("utf-8"))
    if r.randrange(5) == 0 and raw:
        for _ in range(r.randrange(1, 4)):
            raw[r.randrange(len(raw))] = r.randrange(256)
    return bytes(raw)


SCENARIO_BASE = tomllib.loads((ROOT / "configs/scenarios/default.toml").read_text(encoding="utf-8"))
SCENARIO_BASE["scenario"]["plant"] = str(ROOT / "configs/plants/francis_medium_head.toml")
SCENARIO_BASE["scenario"]["params"] = str(ROOT / "configs/params/default.parm")
PLANT_BASE = tomllib.loads((ROOT / "configs/plants/kaplan_low_head.toml").read_text(encoding="utf-8"))


@FUZZ
@given(seed=SEEDS)
@fuzz_case("scenario_loader")
def test_fuzz_scenario_loader(scratch, seed):
    from hil.bench import criteria as C
    from hil.scenario import ScenarioError, load_scenario
    data = gen_mutated_toml(random.Random(seed), SCENARIO_BASE)
    p = scratch / "scenario.toml"
    p.write_bytes(data)
    try:
        sc = load_scenario(p)
    except ScenarioError:
        return
    try:
        C.parse_criteria(sc)                # the criteria are validated against the scenario too
    except ScenarioError:
        pass


@FUZZ
@given(seed=SEEDS)
@fuzz_case("plant_loader")
def test_fuzz_plant_loader(scratch, seed):
    from hil.plant import PlantConfigError, load_plant
    data = gen_mutated_toml(random.Random(seed), PLANT_BASE)
    p = scratch / "plant.toml"
    p.write_bytes(data)
    try:
        load_plant(p)
    except PlantConfigError:
        pass


PARM_VALUES = ("nan", "inf", "-inf", "1e999", "0x10", "1,5", "", "1 2", "true", "5.", "-0", "1e-320", "0.05")
PARM_OTHER = ("# comment", "", "   ", "GOV_BP", "GOV_BP 0.05 # x", "gov_bp 0.05", "GOV_BP\t0.05", "\ufeffGOV_BP 1")


def gen_parm(r: random.Random) -> bytes:
    if r.randrange(6) == 0:
        return r.randbytes(r.randrange(41))
    lines = []
    for _ in range(r.randrange(9)):
        c = r.randrange(4)
        if c < 2:
            v = repr(gen_float(r)) if r.randrange(2) else r.choice(PARM_VALUES)
            lines.append(f"{r.choice(_param_names())} {v}")
        elif c == 2:
            lines.append("".join(chr(r.randrange(1, 0x7FF)) for _ in range(r.randrange(30))).replace("\n", " ")
                         .replace("\r", " "))
        else:
            lines.append(r.choice(PARM_OTHER))
    return "\n".join(lines).encode("utf-8", "surrogatepass")


@FUZZ
@given(seed=SEEDS)
@fuzz_case("parm_loader")
def test_fuzz_parm_loader(scratch, seed):
    from governor_fw.params import ParamStore
    from governor_fw.params.parmfile import ParmError, load_parm
    p = scratch / "defaults.parm"
    p.write_bytes(gen_parm(random.Random(seed)))
    try:
        values = load_parm(str(p))
    except ParmError:
        return
    try:
        ParamStore(None, values)            # what the firmware does with them: a clean refusal
    except ValueError:
        pass


CSV_WORDS = ("", " ", "x", '"', "1e999", "nan", "0.02", "1", "0", "-0.0", "inf", "1,2", '"1,2"', "\u00e9")


def gen_csv(r: random.Random, header_choices: tuple) -> bytes:
    if r.randrange(7) == 0:
        return r.randbytes(r.randrange(81))
    header = [r.choice(header_choices) for _ in range(r.randrange(len(header_choices) + 2))]
    rows = []
    for _ in range(r.randrange(7)):
        n = max(0, len(header) + r.choice((0, 0, 0, -1, 1)))
        rows.append(",".join(repr(gen_float(r)) if r.randrange(2) else r.choice(CSV_WORDS) for _ in range(n)))
    return (",".join(header) + "\n" + "\n".join(rows)).encode("utf-8")


@FUZZ
@given(seed=SEEDS)
@fuzz_case("simulate_input_csv")
def test_fuzz_simulate_input_csv_loader(scratch, seed):
    from hil.plant.simulate import InputError, read_inputs
    data = gen_csv(random.Random(seed), ("t", "gate_cmd", "load", "breaker", "grid_freq", "blade_cmd", "speed", "#x"))
    p = scratch / "inputs.csv"
    p.write_bytes(data)
    try:
        read_inputs(str(p))
    except InputError:
        pass


@FUZZ
@given(seed=SEEDS)
@fuzz_case("trace_csv")
def test_fuzz_trace_csv_loader(scratch, seed):
    from hil.bench.tracefile import TraceFileError, read_csv
    data = gen_csv(random.Random(seed), ("t", "k", "speed", "gate", "gate_cmd", "power", "head", "load", "mode",
                                         "mode_name"))
    p = scratch / "trace.csv"
    p.write_bytes(data)
    try:
        read_csv(p)
    except TraceFileError:
        pass


def gen_json(r: random.Random, depth: int = 0):
    c = r.randrange(8 if depth < 3 else 5)
    if c == 0:
        return None
    if c == 1:
        return bool(r.randrange(2))
    if c == 2:
        return r.randrange(-10**6, 10**6)
    if c == 3:
        return r.choice(SPECIAL_FLOATS[:-3]) if r.randrange(2) else r.uniform(-1e6, 1e6)
    if c == 4:
        return "".join(chr(r.randrange(32, 0x2FF)) for _ in range(r.randrange(8)))
    if c == 5:
        return [gen_json(r, depth + 1) for _ in range(r.randrange(4))]
    return {r.choice(("scenario", "mode", "exit_codes", "mavlink", "notes", "x", "")): gen_json(r, depth + 1)
            for _ in range(r.randrange(4))}


@FUZZ
@given(seed=SEEDS)
@fuzz_case("run_json")
def test_fuzz_run_json_loader(scratch, seed):
    from hil.bench.files import RunFileError, read_run_json
    r = random.Random(seed)
    data = r.randbytes(r.randrange(121)) if r.randrange(4) == 0 else json.dumps(gen_json(r)).encode()
    p = scratch / "run.json"
    p.write_bytes(data)
    try:
        info = read_run_json(p)
    except RunFileError:
        return
    assert isinstance(info, dict)
