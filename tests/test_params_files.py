"""The parameter files the ecosystem reads: every shipped and generated ``.parm`` loads in
pymavlink's ``mavparm`` (what MAVProxy's ``param load`` uses) with the values the firmware
reads, and the ground stations' metadata ``configs/params/apm.pdef.xml`` is the table's."""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from pymavlink.mavparm import MAVParmDict

from governor_fw.params import PARAMS, find, load_parm, parse_parm
from governor_fw.params.mapping import live_kind
from governor_fw.params.pdef import VEHICLE, render
from hil.bench.inputs import write_firmware_params
from hil.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PDEF = ROOT / "configs" / "params" / "apm.pdef.xml"
SHIPPED_PARM = sorted((ROOT / "configs").rglob("*.parm"))
SCENARIOS = sorted((ROOT / "configs" / "scenarios").glob("*.toml"))


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "governor_fw.cli", "params", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)


def assert_mavparm_reads_what_the_firmware_reads(path: Path) -> None:
    said = io.StringIO()
    mav = MAVParmDict()
    with contextlib.redirect_stdout(said):
        assert mav.load(str(path)) is True
    assert "Invalid line" not in said.getvalue(), said.getvalue()
    firmware = load_parm(str(path))
    assert set(mav) == set(firmware), f"{path}: mavparm and the firmware read different names"
    for name, value in firmware.items():
        assert float(mav[name]) == float(value), f"{path}: {name}: mavparm {mav[name]!r}, firmware {value!r}"


@pytest.mark.parametrize("path", SHIPPED_PARM, ids=lambda p: p.name)
def test_shipped_parm_files_load_in_mavparm_with_the_firmware_values(path):
    assert_mavparm_reads_what_the_firmware_reads(path)


def test_the_shipped_defaults_set_enums_by_number_with_the_name_in_a_comment():
    lines = {ln.split()[0]: ln for ln in (ROOT / "configs/params/default.parm").read_text().splitlines()
             if ln.strip() and not ln.startswith("#")}
    assert lines["GOV_ALGO"].split("#")[0].split()[1] == "0" and lines["GOV_ALGO"].endswith("# POSITIONAL")
    assert lines["FTRK_ENABLE"].split("#")[0].split()[1] == "1" and lines["FTRK_ENABLE"].endswith("# ON")


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda p: p.stem)
def test_a_bench_runs_params_parm_loads_in_mavparm(scenario, tmp_path):
    """params.parm as `hil-bench run` writes it (the defaults file plus the scenario's [param])."""
    path = write_firmware_params(load_scenario(scenario), tmp_path)
    assert_mavparm_reads_what_the_firmware_reads(path)


def test_params_export_loads_in_mavparm_with_enum_names_as_comments(tmp_path):
    ee = tmp_path / "ee.bin"
    assert _cli("set", "GOV_ALGO", "pseudo_incr", "--eeprom", str(ee)).returncode == 0
    out = tmp_path / "export.parm"
    done = _cli("export", "--eeprom", str(ee), "-o", str(out))
    assert done.returncode == 0, done.stderr
    assert_mavparm_reads_what_the_firmware_reads(out)
    line = next(ln for ln in out.read_text().splitlines() if ln.startswith("GOV_ALGO"))
    assert line.split()[1] == "2" and line.endswith("# PSEUDO_INCR")
    assert len(load_parm(str(out))) == len(PARAMS)


def test_the_enum_name_form_of_older_files_still_loads():
    assert parse_parm("GOV_ALGO INCREMENTAL\nFTRK_ENABLE off\n") == {"GOV_ALGO": 1, "FTRK_ENABLE": 0}


def test_a_misspelled_name_gets_the_nearest_names():
    with pytest.raises(ValueError, match=r"x.parm:2: unknown parameter 'GATE_RATE_MX'; did you mean 'GATE_RATE_MAX'"):
        parse_parm("GC_BT 0.5\nGATE_RATE_MX 1\n", "x.parm")


def test_apm_pdef_xml_is_up_to_date():
    assert PDEF.read_text(encoding="utf-8") == render(), "run: governor-fw params pdef -o configs/params/apm.pdef.xml"
    assert _cli("pdef", "-o", str(PDEF), "--check").returncode == 0


def test_a_stale_apm_pdef_xml_is_caught(tmp_path):
    stale = tmp_path / "apm.pdef.xml"
    stale.write_text(render().replace("INCREMENTAL", "INCR"), encoding="utf-8")
    done = _cli("pdef", "-o", str(stale), "--check")
    assert done.returncode == 1 and "out of date" in done.stderr


def test_apm_pdef_xml_describes_every_parameter_as_ground_stations_read_it():
    root = ET.parse(PDEF).getroot()
    assert root.tag == "paramfile"
    group = root.find("vehicles/parameters")
    assert group.get("name") == VEHICLE
    params = group.findall("param")
    assert [p.get("name") for p in params] == [f"{VEHICLE}:{d.name}" for d in PARAMS]
    for p in params:
        d = find(p.get("name").split(":", 1)[1])
        fields = {f.get("name"): f.text for f in p.findall("field")}
        lo, hi = (float(x) for x in fields["Range"].split())
        assert (lo, hi) == (d.min, d.max) and p.get("documentation") == d.description
        assert fields.get("Units") == (d.unit or None)
        assert (fields.get("RebootRequired") == "True") == (live_kind(d) == "boot")
        values = {int(v.get("code")): v.text for v in p.findall("values/value")}
        assert values == (d.options or {})
    gov_algo = group.find(f"param[@name='{VEHICLE}:GOV_ALGO']")
    assert [v.text for v in gov_algo.findall("values/value")] == ["POSITIONAL", "INCREMENTAL", "PSEUDO_INCR",
                                                                  "ANALOG_EQUIV"]
