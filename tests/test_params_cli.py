"""`governor-fw params ...` through the command's entry point (what the installed script calls, in this
process), and the generated reference."""

from __future__ import annotations

import os

from governor_fw.params import ParamStore, FAULT_EEPROM_CORRUPT
from governor_fw.params.docgen import render
from tests.support.bench_cli import governor_fw_cli

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _cli(*args, check=True):
    p = governor_fw_cli("params", *args)
    if check:
        assert p.returncode == 0, p.stderr
    return p


def test_parameters_md_is_up_to_date():
    with open(os.path.join(ROOT, "docs", "PARAMETERS.md"), encoding="utf-8") as f:
        assert f.read() == render(), "run: governor-fw params docs -o docs/PARAMETERS.md"
    assert _cli("docs", "-o", os.path.join(ROOT, "docs", "PARAMETERS.md"), "--check").returncode == 0


def test_cli_set_list_export_wipe(tmp_path):
    ee = str(tmp_path / "ee.bin")
    _cli("set", "GC_BT", "2.25", "--eeprom", ee)
    _cli("set", "GOV_ALGO", "analog_equiv", "--eeprom", ee)
    bad = _cli("set", "GC_BT", "nan", "--eeprom", ee, check=False)
    assert bad.returncode == 2 and "finite" in bad.stderr
    bad = _cli("set", "GC_TN", "20", "--eeprom", ee, check=False)      # the law's cross-field rule
    assert bad.returncode == 2 and "GovernorConfig" in bad.stderr
    out = _cli("show", "GC_BT", "GOV_ALGO", "--eeprom", ee).stdout
    assert "2.25" in out and "eeprom" in out and " 3 " in out
    exported = tmp_path / "x.parm"
    _cli("export", "--eeprom", ee, "-o", str(exported))
    assert "GC_BT            2.25" in exported.read_text()
    assert _cli("check", str(exported)).returncode == 0
    _cli("wipe", "--eeprom", ee)
    assert ParamStore.boot(ee).get("GC_BT") == 0.5


def test_cli_errors_name_file_and_line(tmp_path):
    parm = tmp_path / "bad.parm"
    parm.write_text("GC_BT 1\nGATE_T_OPEN fast\n")
    p = _cli("check", str(parm), check=False)
    assert p.returncode == 2 and f"{parm}:2" in p.stderr and "GATE_T_OPEN" in p.stderr
    ee = tmp_path / "ee.bin"
    ee.write_bytes(b"HGEE" + b"\xff" * 40)
    p = _cli("list", "--eeprom", str(ee))
    assert "corrupt" in p.stderr and "booted on defaults" in p.stderr
    assert ee.read_bytes() == b"HGEE" + b"\xff" * 40   # listing never writes the EEPROM
    assert ParamStore.boot(str(ee)).faults & FAULT_EEPROM_CORRUPT


def test_cli_shows_the_boot_values_at_the_control_period(tmp_path):
    ee = str(tmp_path / "ee.bin")
    _cli("set", "GC_BT", "0.6", "--eeprom", ee)
    _cli("set", "GC_TN", "0.1", "--eeprom", ee)                 # valid at the default 20 ms
    bad = _cli("set", "GC_TN", "0.2", "--eeprom", ee, "--period", "0.01", check=False)
    assert bad.returncode == 2 and "acceleration_time" in bad.stderr
    out = _cli("show", "GC_TN", "GC_BT", "--eeprom", ee)
    assert "0.1" in out.stdout.splitlines()[0] and "eeprom" in out.stdout.splitlines()[0]
    fast = _cli("show", "GC_TN", "GC_BT", "--eeprom", ee, "--period", "0.01")
    first, second = fast.stdout.splitlines()
    assert " 0 " in first and "eeprom" not in first and "0.6" in second          # GC_TN on its default
    assert ee in fast.stderr and "GC_TN" in fast.stderr and "refused" in fast.stderr
    assert ParamStore.boot(ee).get("GC_TN") == 0.1              # showing never rewrites the EEPROM


def test_check_refuses_what_the_firmware_would_refuse_at_boot(tmp_path):
    """`params check` passed GATE_MIN > GATE_MAX, which `governor-fw run` then refused (issue 17,
    point 8): the table's cross rules and the law's rules are checked too, naming the file."""
    bad = tmp_path / "bad.parm"
    bad.write_text("GATE_MIN 0.9\nGATE_MAX 0.5\n", encoding="utf-8")
    p = _cli("check", str(bad), check=False)
    assert p.returncode == 2 and "GATE_MIN must be < GATE_MAX" in p.stderr and str(bad) in p.stderr
    from governor_fw.cli import main as fw_main
    assert fw_main(["run", "--bus", "virtual:params-check", "--mavlink", "none", "--params", str(bad),
                    "--ticks", "1", "--boot-wait", "0"]) == 2     # the firmware agrees: refused


def test_check_takes_field_pid_settings_with_the_derivative_on_measurement(tmp_path):
    """b_p Kp T_D / T >= 1/2 (field settings b_t 0.4, T_d 6 s, T_n 1 s at b_p 0.04): refused with the
    derivative on the error, accepted with PID_D_INPUT = 1 (MEASUREMENT)."""
    field = "GOV_BP 0.04\nGC_BT 0.4\nGC_TDASH 6.0\nGC_TN 1.0\n"
    on_error = tmp_path / "on_error.parm"
    on_error.write_text(field, encoding="utf-8")
    p = _cli("check", str(on_error), check=False)
    assert p.returncode == 2 and "b_p Kp T_D / T" in p.stderr and str(on_error) in p.stderr
    on_measurement = tmp_path / "on_measurement.parm"
    on_measurement.write_text(field + "PID_D_INPUT 1\nPID_D_FILT_N 10\n", encoding="utf-8")
    assert _cli("check", str(on_measurement)).returncode == 0


def test_import_saves_a_parm_file_into_the_eeprom_as_one_set(tmp_path):
    """`params import FILE.parm --eeprom FILE`: every value of the file saved in one write (the image
    the C firmware boots from, `governor-fw-c --eeprom`); the rules are checked on the whole new set,
    so lines that each break a cross rule against the image's old values are taken together; a
    refused set writes nothing; other saved values stay."""
    ee = tmp_path / "ee.bin"
    first = tmp_path / "first.parm"
    first.write_text("GATE_MIN 0.6\nGATE_MAX 0.9\nGC_BT 0.6\n", encoding="utf-8")
    done = _cli("import", str(first), "--eeprom", str(ee))
    assert f"{ee}: 3 parameters saved from {first}" in done.stdout
    lower = tmp_path / "lower.parm"
    lower.write_text("GATE_MAX 0.5   # below the saved GATE_MIN 0.6: one set() at a time would refuse it\n"
                     "GATE_MIN 0.4\n", encoding="utf-8")
    _cli("import", str(lower), "--eeprom", str(ee))
    store = ParamStore.boot(str(ee))
    assert (store.get("GATE_MIN"), store.get("GATE_MAX"), store.get("GC_BT")) == (0.4, 0.5, 0.6)
    assert store.faults == 0 and sum(store.saved) == 3
    image = ee.read_bytes()
    for text, said in (("GATE_MAX 0.3\n", "GATE_MIN must be < GATE_MAX"),      # the table's cross rule
                       ("GC_TN 20\n", "GovernorConfig"),                         # the law's rule
                       ("GC_BT fast\n", ":1:")):                                 # a bad line, named
        bad = tmp_path / "bad.parm"
        bad.write_text(text, encoding="utf-8")
        p = _cli("import", str(bad), "--eeprom", str(ee), check=False)
        assert p.returncode == 2 and said in p.stderr and str(bad) in p.stderr, p.stderr
        assert ee.read_bytes() == image      # nothing written
