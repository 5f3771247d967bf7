"""JUnit XML of a suite (hil/bench/junit.py) on hand-made rows: it parses, counts right, and each
verdict is its element (pass: none, fail: <failure> with the criteria that failed, error and invalid:
<error>, counted as errors)."""
import xml.etree.ElementTree as ET

from hil.bench import junit


def _row(name, verdict, reason="", criteria=(), directory=""):
    return {"scenario": name, "file": f"/s/{name}.toml", "dir": directory, "exit_code": {"pass": 0, "fail": 1}.get(verdict, 2),
            "verdict": verdict, "reason": reason, "wall_time_s": 1.5, "criteria": list(criteria)}


def test_each_verdict_is_its_element_with_the_reasons(tmp_path):
    rows = [
        _row("a", "pass", directory="/o/a"),
        _row("b", "fail", "failed: overshoot", [
            {"name": "overshoot", "value": 12.5, "limit": 10.0, "unit": "%", "passed": False, "source": "design value"},
            {"name": "rise", "value": 1.0, "limit": 2.0, "unit": "s", "passed": True}], "/o/b"),
        _row("c", "error", "criterion 'x': reference speed is 0", [
            {"name": "x", "value": None, "limit": 1.0, "passed": False, "error": "reference speed is 0"}], "/o/c"),
        _row("d", "error", "/s/d.toml:3: [scenario] has an unknown field 'durration'"),
        _row("e", "invalid", "invalid: the bench could not keep time (3 missed cycles), not the governor", [], "/o/e"),
    ]
    junit.write(tmp_path / "j.xml", rows, 12.0)
    root = ET.parse(tmp_path / "j.xml").getroot()
    assert (root.get("tests"), root.get("failures"), root.get("errors")) == ("5", "1", "3")
    cases = {c.get("name"): c for c in root.find("testsuite")}
    assert cases["a"].find("failure") is None and cases["a"].find("error") is None
    assert cases["a"].get("time") == "1.500" and cases["a"].get("classname") == "hil-bench.suite"
    fail = cases["b"].find("failure")
    assert fail.get("message") == "failed: overshoot"
    assert fail.text == "overshoot: 12.5 %, limit 10.0 % (design value)"     # only what failed
    assert cases["b"].find("system-out").text == "report: /o/b/report.md"
    assert cases["c"].find("error").get("message") == "criterion 'x': reference speed is 0"
    assert cases["d"].find("error").get("message").endswith("unknown field 'durration'")
    assert cases["d"].find("system-out") is None
    assert cases["e"].find("error").get("type") == "invalid" and cases["e"].find("failure") is None
