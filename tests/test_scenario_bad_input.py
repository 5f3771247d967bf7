"""Bad scenario files: a clear error naming the file and the line, exit 2, before any process starts.

Exercised through the real command (`hil-bench run`), as a user runs it: its entry point
(`hil.bench.cli.main`, what the `hil-bench` script calls) in this process for the many bad
files (tests/support/bench_cli.py: an interpreter start-up each would cost seconds and test
nothing more), and as its own process for the run-directory refusals below.
"""
import subprocess
import sys
from pathlib import Path

import pytest

from hil.bench.criteria import parse_criteria
from hil.bench.report import load_checked
from hil.scenario import ScenarioError
from tests.support.bench_cli import bench_cli

REPO = Path(__file__).resolve().parent.parent
PLANT = REPO / "configs" / "plants" / "francis_medium_head.toml"

HEAD = f'''[scenario]
name = "bad"
plant = "{PLANT}"
duration = 10.0
'''
OK_CRIT = '''
[[criterion]]
name = "c"
metric = "swing"
max = 1.0
'''


def run_bench(tmp_path, text, name="bad.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "run"
    return bench_cli("run", path, "--out", out), path, out


CASES = {
    "unknown_event": (HEAD + '\n[[event]]\nt = 1.0\naction = "explode"\n' + OK_CRIT, 6, "unknown action 'explode'"),
    "missing_field": (HEAD + '\n[[event]]\nt = 1.0\naction = "load"\n' + OK_CRIT, 6, "missing the field 'value'"),
    "out_of_order": (HEAD + '\n[[event]]\nt = 5.0\naction = "start"\n\n[[event]]\nt = 2.0\naction = "stop"\n' + OK_CRIT,
                     11, "before the previous event"),
    "unknown_command": (HEAD + '\n[[event]]\nt = 1.0\naction = "command"\nname = "launch"\n' + OK_CRIT, 6,
                        "the bench sends only user_1"),
    "unknown_metric": (HEAD + '\n[[criterion]]\nname = "c"\nmetric = "vibes"\nmax = 1\n', 6, "unknown or missing metric 'vibes'"),
    "duration_1e12": (HEAD.replace("duration = 10.0", "duration = 1e12") + OK_CRIT, 4,
                      "at most 86400 s (one day of simulated time), got 1e+12"),
    # fault values the plant node refuses: refused by the bench before anything starts (issue 17)
    "fault_delay_fraction": (HEAD + '\n[[event]]\nt = 1.0\naction = "fault"\nsignal = "gate"\nkind = "delay"\n'
                             'value = 2.5\n' + OK_CRIT, 6, "delay value must be a whole number of ticks in 0..10000"),
    "fault_drop_probability": (HEAD + '\n[[event]]\nt = 1.0\naction = "fault"\nsignal = "gate"\nkind = "drop"\n'
                               'value = 5.0\n' + OK_CRIT, 6, "drop value is a probability in 0..1, got 5.0"),
    "fault_noise_negative": (HEAD + '\n[[event]]\nt = 1.0\naction = "fault"\nsignal = "head"\nkind = "noise"\n'
                             'value = -1.0\n' + OK_CRIT, 6, "noise std must be >= 0"),
    "late_limit_beyond_period": (HEAD + 'realtime_late_limit = 0.05\n' + OK_CRIT, 5,
                                 "realtime_late_limit: must be > 0 and at most the period (0.02 s), got 0.05"),
    "criterion_without_limit": (HEAD + '\n[[criterion]]\nname = "c"\nmetric = "swing"\n', 6, "needs a limit"),
    "criterion_bad_window": (HEAD + '\n[[criterion]]\nname = "c"\nmetric = "swing"\nfrom = 8.0\nto = 20.0\nmax = 1\n', 6,
                             "must lie within 0..10.0 s"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_scenario_exits_2_naming_file_and_line(tmp_path, case):
    text, line, message = CASES[case]
    done, path, out = run_bench(tmp_path, text)
    assert done.returncode == 2, done.stderr
    assert f"{path}:{line}:" in done.stderr
    assert message in done.stderr
    assert not out.exists(), "nothing may be started or written for an invalid scenario"


def test_missing_header_field_and_plant(tmp_path):
    done, path, _ = run_bench(tmp_path, '[scenario]\nname = "x"\nduration = 5.0\n')
    assert done.returncode == 2 and f"{path}:1:" in done.stderr and "'plant'" in done.stderr
    done, path, _ = run_bench(tmp_path, HEAD.replace(str(PLANT), "nowhere.toml") + OK_CRIT)
    assert done.returncode == 2 and "plant file" in done.stderr and "does not exist" in done.stderr


def test_existing_run_dir_needs_force(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "run.json").write_text("{}")
    path = tmp_path / "ok.toml"
    path.write_text(HEAD + OK_CRIT)
    done = subprocess.run([sys.executable, "-m", "hil.bench.cli", "run", str(path), "--out", str(out)],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert done.returncode == 2 and "--force" in done.stderr
    assert (out / "run.json").read_text() == "{}"  # untouched


def test_force_refuses_a_foreign_directory(tmp_path):
    out = tmp_path / "precious"
    out.mkdir()
    (out / "thesis.tex").write_text("...")
    path = tmp_path / "ok.toml"
    path.write_text(HEAD + OK_CRIT)
    done = subprocess.run([sys.executable, "-m", "hil.bench.cli", "run", str(path), "--out", str(out), "--force"],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert done.returncode == 2 and "does not look like a run directory" in done.stderr
    assert (out / "thesis.tex").exists()


def test_every_shipped_scenario_validates():
    files = sorted((REPO / "configs" / "scenarios").glob("*.toml"))
    assert len(files) >= 12
    for f in files:
        scenario, crits = load_checked(f)
        assert crits, f
        text = f.read_text(encoding="utf-8")
        # every limit carries its source
        assert all(c.source for c in crits), f"{f}: a criterion without a source"
        assert "[[criterion]]" in text


def test_criterion_errors_name_the_line(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(HEAD + '\n[[criterion]]\nname = "a"\nmetric = "settling_time"\nmax = 3\n', encoding="utf-8")
    from hil.scenario import load_scenario
    with pytest.raises(ScenarioError, match=rf"{path}:6: .*needs 'band'"):
        parse_criteria(load_scenario(path))
    path.write_text(HEAD + '\n[[criterion]]\nname = "a"\nmetric = "swing"\nmax = 3\ncolour = "red"\n', encoding="utf-8")
    with pytest.raises(ScenarioError, match=rf"{path}:6: .*unknown field 'colour'"):
        parse_criteria(load_scenario(path))
    path.write_text(HEAD + '\n[[criterion]]\nname = "a"\nmetric = "droop_error"\ndroop = "GOV_XX"\nmax = 3\n', encoding="utf-8")
    with pytest.raises(ScenarioError, match="names no parameter"):
        parse_criteria(load_scenario(path))


@pytest.mark.parametrize("parm, param_table, says", [
    ("GATE_MIN 0.9\nGATE_MAX 0.5\n", "", "GATE_MIN must be < GATE_MAX"),
    ("NO_SUCH 1\n", "", "unknown parameter 'NO_SUCH'"),
    ("GATE_MIN 0.1\n", "\n[param]\nGATE_MAX = 0.05\n", "GATE_MIN must be < GATE_MAX"),
])
def test_parameters_the_firmware_refuses_are_refused_before_anything_starts(tmp_path, parm, param_table, says):
    """A .parm (or [param]) the firmware refuses at boot surfaced only after both processes had
    started, as 'see firmware.log' (issue 17, point 8): now one line, exit 2, nothing written."""
    (tmp_path / "bad.parm").write_text(parm, encoding="utf-8")
    text = HEAD.replace("duration = 10.0", 'duration = 10.0\nparams = "bad.parm"') + param_table + OK_CRIT
    done, path, out = run_bench(tmp_path, text)
    assert done.returncode == 2, done.stderr
    assert "the firmware refuses these parameters" in done.stderr and says in done.stderr, done.stderr
    assert not out.exists()


# -- everything checked before any process starts, at the scenario's line (issue 14) ---------------

EVENT = '\n[[event]]\nt = 1.0\naction = "param"\nname = "{name}"\nvalue = {value}\n'
PRECHECK = {
    # a misspelled key is named as unknown (with the nearest name), not reported as a missing field
    "misspelled_header_key": (HEAD.replace("duration = 10.0", "durration = 10.0") + OK_CRIT, 4,
                              "[scenario] has an unknown field 'durration' (did you mean 'duration'?)"),
    "misspelled_event_key": (HEAD + '\n[[event]]\nt = 1.0\naction = "load"\nvalu = 0.5\n' + OK_CRIT, 9,
                             "unknown field 'valu' (did you mean 'value'?)"),
    "misspelled_table": (HEAD + '\n[params]\nGC_BT = 0.5\n' + OK_CRIT, 6, "unknown table 'params' (did you mean 'param'?)"),
    "param_unknown_name": (HEAD + '\n[param]\nGC_BT = 0.5\nGATE_RATE_MX = 1.0\n' + OK_CRIT, 8,
                           "[param]: the firmware refuses these parameters: unknown parameter 'GATE_RATE_MX'; "
                           "did you mean 'GATE_RATE_MAX'?"),
    "param_out_of_range": (HEAD + '\n[param]\nGC_BT = 99.0\n' + OK_CRIT, 7, "GC_BT: 99 outside 0.01..5"),
    "param_enum_value": (HEAD + '\n[param]\nGOV_ALGO = 7\n' + OK_CRIT, 7, "GOV_ALGO: 7 outside 0..3"),
    "param_enum_gap": (HEAD + '\n[param]\nCTRL_MODE = 0\n' + OK_CRIT, 7, "CTRL_MODE: 0 outside 1..3"),
    "param_law_rule": (HEAD + '\n[param]\nGC_TN = 20.0\n' + OK_CRIT, 7, "refused by the control law"),
    "param_event_unknown_name": (HEAD + EVENT.format(name="NL_BTT", value=0.6) + OK_CRIT, 6,
                                 "param event NL_BTT = 0.6: the firmware would refuse it: unknown parameter 'NL_BTT'; "
                                 "did you mean 'NL_BT'?"),
    "param_event_law_rule": (HEAD + EVENT.format(name="GC_BT", value=0.5) + EVENT.format(name="GC_TN", value=20)
                             + OK_CRIT, 12, "param event GC_TN = 20.0: the firmware would refuse it"),
    "criterion_signal": (HEAD + '\n[[criterion]]\nname = "c"\nmetric = "swing"\nsignal = "sped"\nmax = 1\n', 9,
                         "criterion 'c': signal = 'sped' is not a column of the run's trace.csv (did you mean 'speed'"),
    "criterion_stroke": (HEAD + '\n[[event]]\nt = 1.0\naction = "grid_freq"\nvalue = 1.0\n' * 3
                         + '\n[[criterion]]\nname = "c"\nmetric = "nonlinearity"\nstroke = "gait"\nmax = 1\n', 24,
                         "stroke = 'gait' is not a column"),
    "criterion_selftune_column": (HEAD + '\n[[criterion]]\nname = "c"\nmetric = "swing"\nsignal = "stune_cov"\n'
                                  'max = 1\n', 9, "only with STUNE_ENABLE = 1 at boot"),
}


@pytest.mark.parametrize("case", sorted(PRECHECK))
def test_mistakes_are_caught_before_any_process_starts_at_the_scenarios_line(tmp_path, case):
    text, line, message = PRECHECK[case]
    done, path, out = run_bench(tmp_path, text)
    assert done.returncode == 2, done.stderr
    assert f"{path}:{line}: " in done.stderr, done.stderr
    assert message in done.stderr, done.stderr
    assert not out.exists(), "nothing may be started or written for an invalid scenario"
    assert "firmware.log" not in done.stderr and "params.parm" not in done.stderr
