"""Parameter table, .parm defaults files and the EEPROM emulation."""

from __future__ import annotations

import math
import os
import struct
import zlib

import pytest
from hypothesis import given, settings, strategies as st

from governor_fw.params import (FAULT_EEPROM_CORRUPT, FAULT_EEPROM_INVALID, FAULT_EEPROM_MISSING,
                                FAULT_EEPROM_WRITE, PARAMS, ParamStore, ParmError, parse_parm)
from governor_fw.params import eeprom
from governor_fw.params.parmfile import format_parm, load_parm
from governor_fw.params.table import ENUM, FLOAT, INT, NAME_MAX, f32

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_table_is_well_formed():
    names = [d.name for d in PARAMS]
    assert len(names) == len(set(names))
    for d in PARAMS:
        assert 0 < len(d.name) <= NAME_MAX
        assert d.ptype in (FLOAT, INT, ENUM)
        assert d.min <= d.default <= d.max
        assert d.description and d.field
        assert d.check(d.default) == (d.default, "")
    # every tunable family the issue lists is present
    for name in ("GOV_ALGO", "NL_BT", "NL_TDASH", "NL_TN", "GC_BT", "GC_TDASH", "GC_TN", "GOV_BP",
                 "GOV_EP", "FDB_WIDTH", "ADB_WIDTH", "OPEN_LIMIT", "START_OPEN", "GATE_MIN", "GATE_MAX",
                 "GATE_RATE_MAX", "PSP_RAMP", "FTRK_ENABLE", "SYNC_WINDOW", "AI_POWER_20MA", "FCAP_CLK_HZ",
                 "IN_WINDOW_MS", "PEER_HB_MS", "SIG_LOSS_S", "TLM_RATE_HZ", "ADT_ENABLE", "ADT_KP_H3P3", "CAM_BL_G5H3"):
        assert any(d.name == name for d in PARAMS), name


@pytest.mark.parametrize("value,reason", [
    (math.nan, "finite"), (math.inf, "finite"), (-math.inf, "finite"), (99.0, "outside"),
    ("x", "not a number"), (True, "not a number")])
def test_check_refuses_bad_float(value, reason):
    d = next(d for d in PARAMS if d.name == "GC_BT")
    v, why = d.check(value)
    assert v is None and reason in why


def test_check_int_and_enum():
    algo = next(d for d in PARAMS if d.name == "GOV_ALGO")
    assert algo.check(2.0) == (2, "")
    assert algo.check(2.5)[0] is None and "integer" in algo.check(2.5)[1]
    assert algo.check(7)[0] is None
    clk = next(d for d in PARAMS if d.name == "FCAP_CLK_HZ")
    assert clk.check(12_000_000.0) == (12_000_000, "")
    assert f32(float(clk.max)) == clk.max  # exact in float32 (MAVLink carries float32)


def test_parm_parse_comments_enums_and_errors(tmp_path):
    vals = parse_parm("# header\nGC_BT 2.5  # inline\n\nGOV_ALGO, POSITIONAL\nADB_WIDTH\t0.001\n", "x.parm")
    assert vals == {"GC_BT": 2.5, "GOV_ALGO": 0, "ADB_WIDTH": 0.001}
    for text, where, why in (("GC_BT 1\nNOPE 2\n", "x.parm:2", "unknown parameter"),
                             ("GC_BT abc\n", "x.parm:1", "not a number"),
                             ("GC_BT nan\n", "x.parm:1", "finite"),
                             ("GC_BT 1e9\n", "x.parm:1", "outside"),
                             ("GOV_ALGO 1.5\n", "x.parm:1", "integer"),
                             ("\n\nGC_BT\n", "x.parm:3", "NAME VALUE"),
                             ("GC_BT 1\nGC_BT 2\n", "x.parm:2", "already set on line 1")):
        with pytest.raises(ParmError) as exc:
            parse_parm(text, "x.parm")
        assert where in str(exc.value) and why in str(exc.value), str(exc.value)
    with pytest.raises(ParmError, match="missing.parm"):
        load_parm(str(tmp_path / "missing.parm"))


def test_default_parm_matches_io_board_conventions():
    vals = load_parm(os.path.join(ROOT, "configs", "params", "default.parm"))
    assert (vals["AI_GATE_4MA"], vals["AI_GATE_20MA"]) == (0.0, 1.0)
    assert (vals["AI_BLADE_4MA"], vals["AI_BLADE_20MA"]) == (0.0, 1.0)
    assert (vals["AI_POWER_4MA"], vals["AI_POWER_20MA"]) == (0.0, 1.25)
    assert (vals["AI_HEAD_4MA"], vals["AI_HEAD_20MA"]) == (0.0, 1.5)
    assert vals["FCAP_CLK_HZ"] == 10_000_000 and vals["FREQ_RATED"] == 50.0
    # and the table defaults agree with it
    table = {d.name: d.default for d in PARAMS}
    for k, v in vals.items():
        assert table[k] == v, k


def test_export_roundtrips_exactly():
    store = ParamStore()
    store.set("GC_BT", 1.2345678)
    store.set("GC_TDASH", f32(5.1))
    assert parse_parm(format_parm(store.values)) == {d.name: v for d, v in zip(PARAMS, store.values)}


def test_defaults_file_applies_only_to_values_never_saved(tmp_path):
    ee = str(tmp_path / "ee.bin")
    parm = tmp_path / "d.parm"
    parm.write_text("GC_BT 3.0\nGC_TDASH 7.0\n")
    s = ParamStore.boot(ee, str(parm))
    assert s.faults == FAULT_EEPROM_MISSING
    assert s.get("GC_BT") == 3.0 and s.get("GC_TDASH") == 7.0
    assert s.set("GC_BT", 2.0) == (True, "")
    s.flush()
    parm.write_text("GC_BT 4.0\nGC_TDASH 8.0\n")
    s2 = ParamStore.boot(ee, str(parm))
    assert s2.faults == 0
    assert s2.get("GC_BT") == 2.0      # saved wins
    assert s2.get("GC_TDASH") == 8.0      # never saved: the defaults file
    s2.wipe()
    assert s2.save()
    s3 = ParamStore.boot(ee, str(parm))
    assert s3.get("GC_BT") == 4.0 and s3.faults == 0 and not any(s3.saved)


def test_save_is_debounced_and_only_on_change(tmp_path):
    ee = str(tmp_path / "ee.bin")
    s = ParamStore(ee)
    s.load()
    assert s.dirty  # missing image: formatted in the background
    assert s.service(0.0) is False or s.saves == 1
    s.service(10.0)
    saves = s.saves
    assert saves == 1
    assert s.set("GOV_BP", 0.05)[0]
    assert not s.service(10.1)            # just changed: debounce
    assert s.set("GOV_BP", 0.06)[0]
    assert not s.service(10.9)            # changed again: timer restarts
    assert not s.service(11.8)
    assert s.service(12.0)
    assert s.saves == saves + 1
    assert s.set("GOV_BP", 0.06) == (True, "")   # same value: nothing to write
    assert not s.dirty and not s.service(100.0)
    assert ParamStore.boot(ee).get("GOV_BP") == 0.06


def test_float_values_are_the_decimal_of_their_float32():
    s = ParamStore()
    assert s.set("GOV_BP", f32(0.03)) == (True, "")   # what a ground station sends
    assert s.get("GOV_BP") == 0.03                     # the double 0.03
    assert f32(s.get("GOV_BP")) == f32(0.03)           # and PARAM_VALUE echoes the same float32


def test_governor_config_from_table_defaults_equals_law_defaults():
    from dataclasses import fields
    from governor_fw.control.governor import GovernorConfig
    from governor_fw.params.mapping import governor_config
    cfg = governor_config(ParamStore().values, period=0.02)
    ref = GovernorConfig()
    for f in fields(GovernorConfig):
        if f.name not in ("adaptive_table", "cam"):
            assert getattr(cfg, f.name) == getattr(ref, f.name), f.name
    assert cfg.cam is None and cfg.adaptive_table is not None
    covered = {d.field.split(".")[0] for d in PARAMS if d.target == "governor"}
    assert covered | {"period"} == {f.name for f in fields(GovernorConfig)}


def test_governor_config_tables_and_live_changes():
    from governor_fw.params.mapping import governor_config
    s = ParamStore()
    assert s.set("CAM_ENABLE", 1)[0] and s.set("ADT_ENABLE", 1)[0] and s.set("ADT_KP_H2P2", 3.0)[0]
    cfg = governor_config(s.values, period=0.01)
    assert cfg.period == 0.01 and cfg.adaptive_enabled is True and cfg.frequency_tracking is True
    assert cfg.cam is not None and abs(cfg.cam.blade(0.5, 1.0) - 0.5) < 1e-12
    cfg.adaptive_table.update(1.0, 0.6)
    assert abs(cfg.adaptive_table.kp - 3.0) < 1e-12


def test_refused_set_leaves_value_and_generation(tmp_path):
    s = ParamStore()
    g = s.generation
    for key, value in (("NOPE", 1.0), ("GC_BT", math.nan), ("GC_BT", math.inf), ("GC_BT", -1.0),
                       ("GOV_ALGO", 1.5), ("GATE_MIN", 1.0), ("ADT_HEAD_2", 0.5)):
        ok, reason = s.set(key, value)
        assert not ok and reason, (key, value)
    assert s.values == [d.default for d in PARAMS] and s.generation == g and not s.dirty
    assert s.set("GOV_ALGO", 3.0) == (True, "") and s.get("GOV_ALGO") == 3 and s.generation == g + 1


def _saved_image(tmp_path) -> tuple[str, bytes]:
    ee = str(tmp_path / "ee.bin")
    s = ParamStore(ee)
    s.set("GC_BT", 2.5)
    s.set("GOV_ALGO", 2)
    s.flush()
    with open(ee, "rb") as f:
        return ee, f.read()


def test_image_format(tmp_path):
    _, img = _saved_image(tmp_path)
    assert img[:4] == b"HGEE"
    magic, ver, tver, seq, n, rsize = struct.unpack_from("<4sHHIHH", img)
    assert (ver, seq, n, rsize) == (1, 1, 2, 21) and len(img) == 16 + 21 * n + 4
    assert struct.unpack_from("<I", img, len(img) - 4)[0] == zlib.crc32(img[:-4])
    assert img[16:32].rstrip(b"\0") == b"GOV_ALGO" and img[32] == 6


@pytest.mark.parametrize("damage", ["truncate", "flip", "magic", "version", "empty", "garbage"])
def test_corrupt_image_boots_on_defaults_with_fault(tmp_path, damage):
    ee, img = _saved_image(tmp_path)
    bad = {"truncate": img[:-7], "flip": img[:20] + bytes([img[20] ^ 0x40]) + img[21:],
           "magic": b"XXXX" + img[4:], "version": img[:4] + b"\x09\x00" + img[6:], "empty": b"",
           "garbage": os.urandom(200)}[damage]
    with open(ee, "wb") as f:
        f.write(bad)
    s = ParamStore.boot(ee, os.path.join(ROOT, "configs", "params", "default.parm"))
    assert s.faults & FAULT_EEPROM_CORRUPT
    assert s.get("GC_BT") == 0.5 and s.get("GOV_ALGO") == 0 and not any(s.saved)
    assert any("corrupt" in t for _sev, t in s.messages)
    assert not os.path.exists(ee + ".bad")
    s.service(0.0)
    s.service(5.0)                               # background rewrite of a fresh image
    with open(ee + ".bad", "rb") as f:           # the bad image kept for inspection
        assert f.read() == bad
    assert ParamStore.boot(ee).faults == 0


def test_invalid_records_are_dropped_not_used(tmp_path):
    ee = str(tmp_path / "ee.bin")
    recs = [("GC_BT", eeprom.MAV_REAL32, 2.5), ("GONE_PARAM", eeprom.MAV_REAL32, 1.0),
            ("GOV_ALGO", eeprom.MAV_INT32, 9), ("CTRL_MODE", eeprom.MAV_INT32, 2), ("GOV_BP", eeprom.MAV_INT32, 1),
            ("GC_TDASH", eeprom.MAV_REAL32, math.nan)]
    with open(ee, "wb") as f:
        f.write(eeprom.encode(recs, 1, 1))
    s = ParamStore.boot(ee)
    assert s.faults == FAULT_EEPROM_INVALID
    assert s.get("GC_BT") == 2.5 and s.get("CTRL_MODE") == 2
    assert s.get("GOV_ALGO") == 0 and s.get("GOV_BP") == 0.04 and s.get("GC_TDASH") == 5.0


def test_write_failure_is_a_fault_and_recovers(tmp_path):
    ee = str(tmp_path / "ee.bin")
    s = ParamStore(ee)
    (tmp_path / "file").write_text("")
    s.path = str(tmp_path / "file" / "ee.bin")   # a directory that is a file: ENOTDIR even for root
    s.set("GOV_BP", 0.05)
    s.service(0.0)
    assert not s.service(10.0) and s.faults & FAULT_EEPROM_WRITE
    assert any("write failed" in t for _sev, t in s.messages)
    s.path = ee
    assert not s.service(12.0)                    # retry is paced
    assert s.service(20.0) and not s.faults & FAULT_EEPROM_WRITE
    assert ParamStore.boot(ee).get("GOV_BP") == 0.05


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, len(PARAMS) - 1), st.floats(allow_nan=True, allow_infinity=True)),
                max_size=12))
def test_eeprom_roundtrip_property(tmp_path_factory, sets):
    ee = str(tmp_path_factory.mktemp("ee") / "ee.bin")
    s = ParamStore(ee)
    for i, v in sets:
        s.set(i, v)
    s.flush()
    s2 = ParamStore.boot(ee)
    assert s2.values == s.values and bytes(s2.saved) == bytes(s.saved)
    assert all(math.isfinite(v) for v in s2.values)


# -- EEPROM fault rule -----------------------------------------------------------------------

def test_missing_image_is_a_first_boot_notice_cleared_by_the_first_save(tmp_path):
    from governor_fw.params import FAULT_REPORTED
    ee = str(tmp_path / "ee.bin")
    s = ParamStore.boot(ee)
    assert s.faults == FAULT_EEPROM_MISSING and not s.faults & FAULT_REPORTED
    assert [t for _sev, t in s.messages] == ["EEPROM missing (first boot): defaults"]
    s.service(0.0)
    assert s.service(5.0)                     # the background formats a fresh image
    assert s.faults == 0 and ParamStore.boot(ee).faults == 0


@pytest.mark.parametrize("ack", ["reset", "set", "save", "wipe"])
def test_corrupt_image_fault_stays_until_reset_or_operator_save(tmp_path, ack):
    from governor_fw.params import FAULT_LATCHED, FAULT_REPORTED
    ee, img = _saved_image(tmp_path)
    with open(ee, "wb") as f:
        f.write(img[:-3])
    s = ParamStore.boot(ee)
    assert s.faults == FAULT_EEPROM_CORRUPT and s.faults & FAULT_REPORTED and s.faults & FAULT_LATCHED
    s.service(0.0)
    assert s.service(5.0) and os.path.exists(ee + ".bad")        # image rewritten in the background ...
    assert s.faults == FAULT_EEPROM_CORRUPT                       # ... but the fault stays until acknowledged
    assert not s.save(6.0) or s.faults == FAULT_EEPROM_CORRUPT    # a plain save is no acknowledgement
    if ack == "reset":
        assert s.reset_faults() and not s.reset_faults()
    elif ack == "set":
        assert s.set("GC_BT", 0.7)[0] and s.faults                # accepted, not yet saved: still raised
        s.service(7.0)
        assert s.service(9.0)
    elif ack == "save":
        assert s.save(7.0, acknowledge=True)
    else:
        s.wipe()
        assert s.flush()
    assert s.faults == 0
    assert any("EEPROM fault" in t for _sev, t in s.messages)


def test_invalid_records_fault_is_latched_too(tmp_path):
    ee = str(tmp_path / "ee.bin")
    with open(ee, "wb") as f:
        f.write(eeprom.encode([("GC_BT", eeprom.MAV_REAL32, 2.5), ("GONE_PARAM", eeprom.MAV_REAL32, 1.0)], 1, 1))
    s = ParamStore.boot(ee)
    assert s.faults == FAULT_EEPROM_INVALID and s.get("GC_BT") == 2.5
    s.service(0.0)
    assert s.service(5.0) and s.faults == FAULT_EEPROM_INVALID    # rewritten without the record, still raised
    assert ParamStore.boot(ee).faults == 0                        # the next boot finds a clean image
    assert s.reset_faults() and s.faults == 0


# -- boot path: values the control law refuses at the running period ------------------------

def _eeprom_with(tmp_path, **values) -> str:
    ee = str(tmp_path / "ee.bin")
    s = ParamStore(ee)
    for k, v in values.items():
        assert s.set(k, v)[0], k
    assert s.flush()
    return ee


def test_boot_config_falls_back_for_the_refused_values_only(tmp_path):
    from governor_fw.params import FAULT_REPORTED, boot_config
    from governor_fw.params.mapping import governor_config
    # b_p Kp T_D / T = 0.04 * 0.1 / (0.6 T): 0.33 at 20 ms (valid), 0.67 at 10 ms (refused)
    ee = _eeprom_with(tmp_path, GC_TN=0.1, GC_BT=0.6, OPEN_LIMIT=0.9)
    s = ParamStore.boot(ee)
    with pytest.raises(ValueError, match="acceleration_time"):      # what the app met before
        governor_config(s, 0.01)
    cfg, faults, msgs = boot_config(ParamStore.boot(ee), 0.02)
    assert (cfg.acceleration_time, cfg.temporary_droop, faults, msgs) == (0.1, 0.6, 0, [])
    s = ParamStore.boot(ee)
    cfg, faults, msgs = boot_config(s, 0.01)
    assert cfg.period == 0.01 and cfg.acceleration_time == 0.0      # the refused value on its default
    assert cfg.temporary_droop == 0.6 and cfg.opening_limit == 0.9  # the others as saved
    assert faults == FAULT_EEPROM_INVALID and faults & FAULT_REPORTED and s.faults == faults
    assert len(msgs) == 1 and ee in msgs[0] and "GC_TN" in msgs[0] and "0.01" in msgs[0], msgs
    assert s.get("GC_TN") == 0.0 and not s.saved[PARAMS.index(next(d for d in PARAMS if d.name == "GC_TN"))]
    assert any("GC_TN refused" in t and len(t) <= 50 for _sev, t in s.messages)
    s.flush()                                                       # nothing is written by the fallback itself
    assert ParamStore.boot(ee).get("GC_TN") == 0.1


def test_boot_config_falls_back_to_all_saved_values_when_the_field_is_not_saved(tmp_path):
    from governor_fw.params import boot_config
    parm = tmp_path / "d.parm"
    parm.write_text("GC_TN 0.05\n")                 # valid at 10 ms with the default b_p ...
    ee = _eeprom_with(tmp_path, GOV_BP=0.07, NL_BT=0.9)   # ... not with this saved b_p (0.7 >= 0.5)
    s = ParamStore.boot(ee, str(parm))
    cfg, faults, msgs = boot_config(s, 0.01)
    assert cfg.acceleration_time == 0.05 and cfg.permanent_droop == 0.04 and cfg.no_load_temporary_droop == 0.5   # the table default
    assert faults == FAULT_EEPROM_INVALID and {m.split(" = ")[0].split(": ")[1] for m in msgs} == {"GOV_BP", "NL_BT"}


def test_boot_config_refuses_defaults_the_law_rejects_naming_the_file(tmp_path):
    from governor_fw.params import boot_config
    parm = tmp_path / "fast.parm"
    parm.write_text("GC_TN 0.1\nGC_BT 0.6\n")       # fine at 20 ms, refused at 10 ms
    assert boot_config(ParamStore.boot(None, str(parm)), 0.02)[1] == 0
    with pytest.raises(ValueError) as exc:
        boot_config(ParamStore.boot(str(tmp_path / "ee.bin"), str(parm)), 0.01)
    assert "fast.parm" in str(exc.value) and "acceleration_time" in str(exc.value)


def test_explicit_saves_are_coalesced_one_write_per_interval(tmp_path):
    """MAV_CMD_PREFLIGHT_STORAGE bursts (issue 17): at most one write per interval, none of an
    identical image, a request within the interval makes exactly one write due at its end."""
    from governor_fw.params import eeprom
    from governor_fw.params.store import SAVE_IDENTICAL, SAVE_QUEUED, SAVE_WRITTEN
    ee = tmp_path / "ee.bin"
    s = ParamStore(str(ee))
    s.load()                                             # missing: a write is needed
    assert s.request_save(0.0, acknowledge=True) == SAVE_WRITTEN
    assert [s.request_save(0.001 * i, acknowledge=True) for i in range(1, 2000)] == [SAVE_IDENTICAL] * 1999
    assert s.saves == 1
    assert s.set("GOV_BP", 0.05)[0]
    assert all(s.request_save(0.5 + 0.0001 * i) == SAVE_QUEUED for i in range(1000))
    assert s.saves == 1 and not s.service(0.9)           # within the interval: nothing written
    assert s.service(1.0) and s.saves == 2               # the one due write, at the interval's end
    assert not s.service(5.0) and s.saves == 2           # and only one
    assert eeprom.decode(ee.read_bytes())[1] == 2
    assert ParamStore.boot(str(ee)).get("GOV_BP") == 0.05
    assert s.save_requests == 3000 and s.saves_coalesced == 1999 + 999   # all but the two writes
