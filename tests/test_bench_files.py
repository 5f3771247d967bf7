"""Nothing lost, nothing leaked: the bench's run directory and the files a scenario names, through
the command line (`hil-bench run|report|suite`), each case one an adversarial run found."""
from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from hil.bench import files
from tests.support.bench_cli import bench_cli

REPO = Path(__file__).resolve().parent.parent
PLANT = REPO / "configs/plants/francis_medium_head.toml"
PARAMS = REPO / "configs/params/default.parm"
needs_root = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                reason="needs root (private network namespace, tmpfs mount)")

HEAD = f'''[scenario]
name = "files"
plant = "PLANT"
params = "{PARAMS}"
duration = 4.0
period = 0.02
initial = "no_load"

[[event]]
t = 0.0
action = "start"

[[criterion]]
name = "speed_held"
metric = "max_deviation"
signal = "speed"
from = 1.0
reference = 1.0
unit = "%"
max = 5.0
source = "test"
'''


def scenario(tmp: Path, name: str = "s.toml", plant: Path = PLANT, text: str | None = None) -> Path:
    path = tmp / name
    path.write_text((text or HEAD).replace("PLANT", str(plant)), encoding="utf-8")
    return path


def bench(*args, timeout=180):
    return subprocess.run([sys.executable, "-m", "hil.bench.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=REPO, timeout=timeout)


def one_line(done: subprocess.CompletedProcess, prog: str = "hil-bench run:") -> str:
    lines = [line for line in done.stderr.splitlines() if line.startswith(prog) and "namespace:" not in line]
    assert len(lines) == 1, done.stderr
    assert "Traceback" not in done.stderr
    return lines[0]


# -- --force and --out ------------------------------------------------------------------------
def test_force_never_deletes_a_folder_that_merely_holds_a_scenario_toml(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "scenario.toml").write_text("# my notes\n")
    (out / "thesis.tex").write_text("...")
    done = bench("run", scenario(tmp_path), "--out", out, "--force")
    assert done.returncode == 2 and "not a run directory" in one_line(done) or "does not look like" in done.stderr
    assert (out / "thesis.tex").read_text() == "..." and (out / "scenario.toml").read_text() == "# my notes\n"


def test_force_never_deletes_the_runs_own_inputs(tmp_path):
    """`hil-bench run DIR/scenario.toml --out DIR --force` (re-running a run's copy): refused, DIR intact."""
    out = tmp_path / "run"
    out.mkdir()
    files.atomic_write_text(out / "run.json", json.dumps({"scenario": "x", "versions": {}}))
    own = scenario(out, "scenario.toml")
    shutil.copyfile(PLANT, out / "plant.toml")
    done = bench("run", own, "--out", out, "--force")
    assert done.returncode == 2 and "holds this run's own input" in one_line(done)
    assert own.is_file() and (out / "plant.toml").is_file() and (out / "run.json").is_file()


@pytest.mark.parametrize("out_name, words", [("afile", "is a file, not a directory"),
                                             ("afile/sub", "cannot create the run directory")])
def test_out_that_cannot_be_a_run_directory_is_one_line(tmp_path, out_name, words):
    (tmp_path / "afile").write_text("x")
    out = tmp_path / out_name
    done = bench("run", scenario(tmp_path), "--out", out)
    assert done.returncode == 2 and words in one_line(done)


# -- files a scenario names ------------------------------------------------------------------------
def test_a_system_file_named_as_plant_is_refused_before_anything_is_written(tmp_path):
    secret = tmp_path / "shadow"
    secret.write_text("root:$6$secret:19000:0:99999:7:::\n")
    secret.chmod(0o600)
    out = tmp_path / "run"
    done = bench("run", scenario(tmp_path, plant=secret), "--out", out)
    assert done.returncode == 2 and str(secret) in one_line(done)
    assert not out.exists()
    done = bench("run", scenario(tmp_path, plant=Path("/dev/zero")), "--out", out)
    assert done.returncode == 2 and "not a regular file" in one_line(done) and not out.exists()


def test_copies_of_inputs_are_never_more_readable_than_the_originals(tmp_path):
    src = tmp_path / "plant.toml"
    shutil.copyfile(PLANT, src)
    src.chmod(0o600)
    files.copy_input(src, tmp_path / "copy.toml", "plant file")
    assert stat.S_IMODE((tmp_path / "copy.toml").stat().st_mode) == 0o600
    src.chmod(0o664)
    files.copy_input(src, tmp_path / "copy.toml", "plant file")
    assert stat.S_IMODE((tmp_path / "copy.toml").stat().st_mode) == 0o644


@pytest.mark.parametrize("what", ["scenario", "params"])
def test_non_utf8_inputs_are_one_line_errors(tmp_path, what):
    if what == "scenario":
        path = tmp_path / "s.toml"
        path.write_bytes(b"\xff\xfe[scenario]\n")
    else:
        parm = tmp_path / "bad.parm"
        parm.write_bytes(b"GOV_BP \xff\xfe\n")
        path = scenario(tmp_path, text=HEAD.replace(str(PARAMS), str(parm)))
    out = tmp_path / "run"
    done = bench("run", path, "--out", out)
    assert done.returncode == 2 and "not UTF-8" in one_line(done) and not out.exists()


@pytest.mark.parametrize("top, words", [("event = [1, 2]", "'event' must be an array of tables"),
                                        ("param = 5", "'param' must be a table")])
def test_wrongly_shaped_tables_are_file_errors(tmp_path, top, words):
    path = scenario(tmp_path, text=top + "\n" + HEAD.replace('[[event]]\nt = 0.0\naction = "start"\n', ""))
    done = bench("run", path, "--out", tmp_path / "run")
    assert done.returncode == 2 and words in one_line(done) and str(path) in one_line(done)


# -- hil-bench report on a damaged or hostile run directory ------------------------------------------
def _run_dir(tmp: Path, speed: float = 1.0) -> Path:
    """A hand-made run directory: scenario copy, plant, a constant trace."""
    out = tmp / "run"
    out.mkdir()
    shutil.copyfile(PLANT, out / "plant.toml")
    (out / "scenario.toml").write_text(HEAD.replace("PLANT", "plant.toml").replace(f'params = "{PARAMS}"\n', ""))
    rows = ["t,k,speed,gate"] + [f"{k * 0.02:.2f},{k},{speed},0.5" for k in range(201)]
    (out / "trace.csv").write_text("\n".join(rows) + "\n")
    return out


def test_report_replaces_links_and_never_writes_through_them(tmp_path):
    out = _run_dir(tmp_path)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    (out / "metrics.json").symlink_to(victim)
    (out / "report.md").symlink_to(victim)
    done = bench_cli("report", out)
    assert done.returncode == 0, done.stdout + done.stderr
    assert victim.read_text() == "precious\n"
    assert not (out / "metrics.json").is_symlink() and json.loads((out / "metrics.json").read_text())["verdict"] == "pass"


def test_report_does_not_read_through_a_link_out_of_the_run_directory(tmp_path):
    out = _run_dir(tmp_path)
    outside = tmp_path / "elsewhere.csv"
    shutil.move(out / "trace.csv", outside)
    (out / "trace.csv").symlink_to(outside)
    done = bench_cli("report", out)
    assert done.returncode == 2
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["verdict"] == "error" and "link out of the run directory" in metrics["reason"]


@pytest.mark.parametrize("damage", ["trace", "run_json", "trace_binary"])
def test_report_on_corrupt_files_is_an_error_verdict(tmp_path, damage):
    out = _run_dir(tmp_path)
    if damage == "trace":
        (out / "trace.csv").write_text("t,k,speed\n0,0\n1,\n")
    elif damage == "trace_binary":
        (out / "trace.csv").write_bytes(b"\x00\xff\xfe" * 100)
    else:
        (out / "run.json").write_text("{not json")
    done = bench_cli("report", out)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["verdict"] == "error" and metrics["reason"]
    assert (out / "report.md").is_file()


def test_relative_criterion_against_a_zero_reference_is_an_error_row(tmp_path):
    """The unit tripped or never started: speed 0 at the reference of a relative criterion."""
    out = _run_dir(tmp_path, speed=0.0)
    text = (out / "scenario.toml").read_text().replace("reference = 1.0", 'reference = "initial"\nrelative = true')
    (out / "scenario.toml").write_text(text)
    done = bench_cli("report", out)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["verdict"] == "error" and "cannot be computed" in metrics["reason"]
    assert metrics["criteria"][0]["error"] and (out / "report.md").is_file()


# -- runs -----------------------------------------------------------------------------------------------
@needs_root
def test_suite_runs_the_good_scenarios_when_one_is_bad(tmp_path):
    folder = tmp_path / "scen"
    folder.mkdir()
    scenario(folder, "good.toml")
    (folder / "broken.toml").write_text("[scenario]\nname = 'x'\nduration = 'long'\n")
    done = bench("suite", folder, "--out", tmp_path / "out", "--jobs", "1", timeout=300)
    assert done.returncode == 2, done.stdout + done.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    verdicts = {r["scenario"]: r["verdict"] for r in summary["runs"]}
    assert verdicts == {"good": "pass", "broken": "error"}
    assert "broken.toml" in next(r["reason"] for r in summary["runs"] if r["scenario"] == "broken")


@needs_root
def test_a_full_disk_is_an_error_verdict_and_keeps_whole_files(tmp_path):
    out = tmp_path / "small"
    out.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=160k", "tmpfs", str(out)], check=True)
    try:
        done = bench("run", scenario(tmp_path), "--out", out / "run", "--gcs", "none")
        assert done.returncode == 2, done.stdout + done.stderr
        assert "Traceback" not in done.stdout
        assert "ERROR" in done.stdout + done.stderr or "error" in done.stdout
        run_json = out / "run" / "run.json"
        if run_json.exists():
            assert json.loads(run_json.read_text())        # whole, never 0 bytes
        for leftover in (out / "run").glob(".*.tmp"):
            pytest.fail(f"temporary file left behind: {leftover}")
    finally:
        subprocess.run(["umount", str(out)], check=False)
