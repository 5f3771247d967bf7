"""Plant files: every shipped file loads; bad files are refused naming file and key;
transducers (range, resolution, offset, noise, saturation, determinism)."""
from __future__ import annotations

import copy
import math
import statistics
import tomllib
from pathlib import Path

import pytest

from hil.plant import PlantConfigError, load_plant, plant_from_dict

ROOT = Path(__file__).resolve().parents[1]
PLANTS = ROOT / "configs/plants"
NAMES = ["textbook_linear", "francis_medium_head", "high_head_elastic", "kaplan_low_head"]


def doc_of(name):
    return tomllib.loads((PLANTS / f"{name}.toml").read_text())


@pytest.mark.parametrize("name", NAMES)
def test_shipped_plant_files_load_and_sit_still(name):
    p = load_plant(PLANTS / f"{name}.toml")
    st = p.reset("operating_point" if p.kind == "linear" else "no_load")
    s0 = (st.speed, st.gate, st.head, st.flow)
    for _ in range(100):
        st = p.step(0.02)
    assert (st.speed, st.gate, st.head, st.flow) == pytest.approx(s0, abs=1e-9)  # a true steady state
    assert p.config.name == name


def write(tmp_path, doc_text):
    f = tmp_path / "bad.toml"
    f.write_text(doc_text)
    return f


def _toml(doc):
    """Tiny TOML writer for the test documents (tables of scalars / lists)."""
    lines = []

    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v + '"'
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, float) and math.isnan(v):
            return "nan"
        if isinstance(v, float) and math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)

    def table(prefix, d):
        scal = {k: v for k, v in d.items() if not isinstance(v, dict)}
        lines.append(f"[{prefix}]")
        for k, v in scal.items():
            lines.append(f"{k} = {val(v)}")
        for k, v in d.items():
            if isinstance(v, dict):
                table(f"{prefix}.{k}", v)

    for k, v in doc.items():
        table(k, v)
    return "\n".join(lines) + "\n"


def mutate(name, section, key, value, drop=False):
    doc = copy.deepcopy(doc_of(name))
    sec = doc
    for part in section.split("."):
        sec = sec[part]
    if drop:
        del sec[key]
    else:
        sec[key] = value
    return doc


BAD = [
    ("francis_medium_head", "penstock", "T_w", None, True, "penstock.T_w", "missing"),
    ("francis_medium_head", "penstock", "T_w", 0.0, False, "penstock.T_w", "> 0"),
    ("francis_medium_head", "penstock", "T_w", -1.0, False, "penstock.T_w", "> 0"),
    ("francis_medium_head", "penstock", "T_w", float("nan"), False, "penstock.T_w", "finite"),
    ("francis_medium_head", "unit", "T_a", float("inf"), False, "unit.T_a", "finite"),
    ("francis_medium_head", "unit", "T_a", "8", False, "unit.T_a", "number"),
    ("francis_medium_head", "unit", "T_aa", 8.0, False, "unit.T_aa", "unknown"),
    ("francis_medium_head", "servo", "stroke_min", 1.0, False, "servo.stroke_min", "reversed"),
    ("francis_medium_head", "servo", "stroke_max", 0.5, False, "turbine.gate_full_load", "stroke limits"),
    ("francis_medium_head", "turbine", "gate_no_load", 0.95, False, "turbine.gate_no_load", "gate_full_load"),
    ("francis_medium_head", "servo", "T_y", 0.0, False, "servo.T_y", "> 0"),
    ("francis_medium_head", "io.gate", "range", [0.5, 0.5], False, "io.gate.range", "distinct"),
    ("francis_medium_head", "io.head", "noise_std", -0.1, False, "io.head.noise_std", ">= 0"),
    ("francis_medium_head", "io.unit_freq", "pulses_per_revolution", 2.5, False, "io.unit_freq.pulses_per_revolution", "integer"),
    ("high_head_elastic", "penstock", "T_w", 1.2, False, "penstock.Z_p", "exactly one"),
    ("high_head_elastic", "penstock", "T_e", None, True, "penstock.T_e", "missing"),
    ("textbook_linear", "linear", "e_qh", 0.0, False, "linear.e_qh", "> 0"),
    ("textbook_linear", "linear", "e_y", None, True, "linear.e_y", "missing"),
    ("textbook_linear", "penstock", "type", "elastic", False, "penstock.type", "rigid"),
    ("kaplan_low_head", "kaplan", "cam_head", [1.0, 0.8, 1.2], False, "kaplan.cam_head", "increasing"),
    ("kaplan_low_head", "kaplan", "cam_blade", [[0.0, 1.0]], False, "kaplan.cam_blade", "rows"),
    ("textbook_linear", "plant", "model", "quadratic", False, "plant.model", "linear"),
]


@pytest.mark.parametrize("name,section,key,value,drop,where,text", BAD)
def test_bad_plant_files_name_file_and_key(tmp_path, name, section, key, value, drop, where, text):
    doc = mutate(name, section, key, value, drop)
    f = write(tmp_path, _toml(doc))
    with pytest.raises(PlantConfigError) as ei:
        load_plant(f)
    msg = str(ei.value)
    assert str(f) in msg and where in msg and text in msg, msg
    assert isinstance(ei.value, ValueError)


def test_unreadable_and_syntax_errors(tmp_path):
    with pytest.raises(PlantConfigError, match="cannot read"):
        load_plant(tmp_path / "nope.toml")
    f = write(tmp_path, "[plant\nname = 1\n")
    with pytest.raises(PlantConfigError, match="TOML syntax"):
        load_plant(f)
    f = write(tmp_path, _toml({**doc_of("francis_medium_head"), "turbin": {"x": 1.0}}))
    with pytest.raises(PlantConfigError, match=r"\[turbin\]"):
        load_plant(f)
    d = doc_of("francis_medium_head")
    del d["io"]["head"]
    with pytest.raises(PlantConfigError, match=r"\[io.head\].*missing"):
        plant_from_dict(d, "x.toml")


def transducer_plant(**io):
    doc = copy.deepcopy(doc_of("francis_medium_head"))
    for ch, d in io.items():
        doc["io"][ch].update(d)
    return plant_from_dict(doc, "io test")


def test_transducer_offset_resolution_saturation():
    p = transducer_plant(gate={"noise_std": 0.0, "resolution": 0.01, "offset": 0.003, "range": [0.0, 1.0]},
                         power={"noise_std": 0.0, "range": [0.0, 1.25]},
                         unit_freq={"noise_std": 0.0, "offset": 0.001})
    st = p.reset({"gate": 0.6})
    r = p.measure(st)
    assert r.gate == pytest.approx(0.60)  # 0.603 quantized to 0.01
    st = p.reset({"gate": 0.6, "breaker": True})
    assert p.measure(st).unit_freq == pytest.approx(1.001)
    # saturation at NAMUR 20.5 mA: power span 0..1.25 -> 1.2890625 pu
    st.power = 3.0
    assert p.measure(st).power == pytest.approx(1.25 * 16.5 / 16)
    st.power = -1.0
    assert p.measure(st).power == pytest.approx(-1.25 * 0.2 / 16)
    ch = p.transducers.channels["power"]
    assert ch.current_ma(0.625) == pytest.approx(12.0)
    assert p.transducers.channels["unit_freq"].pulse_hz_at_rated == pytest.approx(50.0)


def test_transducer_noise_is_seeded_and_has_its_std():
    p = transducer_plant(head={"noise_std": 0.01, "resolution": 0.0})
    st = p.reset({"gate": 0.5})
    a = [p.measure(st).head for _ in range(5000)]
    p.reset({"gate": 0.5})
    b = [p.measure(st).head for _ in range(5000)]
    assert a == b  # deterministic, restarted by reset
    assert statistics.pstdev(a) == pytest.approx(0.01, rel=0.05)
    assert statistics.fmean(a) == pytest.approx(st.head, abs=0.001)


@pytest.mark.parametrize("key, value, says", [
    ("unit.T_a", 1e-9, "unit.T_a: must be >= 0.1 s"),
    ("servo.T_y", 1e-7, "servo.T_y: must be 0 or >= 0.001 s"),
    ("servo.T_p", 1e-6, "servo.T_p: must be 0 or >= 0.001 s"),
    ("penstock.T_w", 1e-6, "penstock.T_w: must be >= 0.05 s"),
    ("solver.max_substep", 1e-9, "solver.max_substep: must be >= 0.0001 s"),
])
def test_time_constants_too_small_to_integrate_are_refused(tmp_path, key, value, says):
    """Tiny time constants hung the plant ~30 s with a misleading error, T_a = 1e-9 gave a speed of
    4.6e10 pu (issue 17, point 8): refused at load, naming the file and the key."""
    doc = tomllib.loads((PLANTS / "francis_medium_head.toml").read_text(encoding="utf-8"))
    section, name = key.split(".")
    doc.setdefault(section, {})[name] = value
    lines = []
    for sec, table in doc.items():
        lines.append(f"[{sec}]")
        lines += [f"{k} = {v!r}" if not isinstance(v, str) else f'{k} = "{v}"' for k, v in table.items()
                  if not isinstance(v, dict)]
        for sub, t in table.items():
            if isinstance(t, dict):
                lines.append(f"[{sec}.{sub}]")
                lines += [f"{k} = {v!r}" for k, v in t.items()]
    path = tmp_path / "tiny.toml"
    path.write_text("\n".join(lines).replace("True", "true").replace("False", "false"), encoding="utf-8")
    with pytest.raises(PlantConfigError, match=r"tiny\.toml: " + says.replace(".", r"\.")):
        load_plant(path)
