"""Every point of a sweep validated before anything starts.

Each point's files are read by the same loaders `hil-bench run` and the plant node use
(scenario + criteria: `hil.bench.report.load_checked`; plant file: `hil.plant.load_plant`),
and the parameter file the firmware would boot with (`hil.bench.inputs.write_firmware_params`)
by the firmware's own check, `governor-fw params check` (the bench and the firmware meet on
the command line, never by import). Each axis is first tried alone, so a bad value is
reported at its own line; then every whole point (values that are fine alone but not
together). Errors are SweepError `file:line: ...`.
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from tomlkit.exceptions import TOMLKitError

from hil.bench import report as R
from hil.bench.inputs import write_firmware_params
from hil.bench.sweep.derive import PointFiles, write_files
from hil.bench.sweep.spec import Point, Sweep, SweepError
from hil.plant import PlantConfigError, load_plant
from hil.scenario import ScenarioError, load_scenario

PARAM_CANDIDATES = 8  # values of one parameter axis given to the firmware's check (ranges: the extremes)


def _candidates(values: list[Any], limit: int) -> list[Any]:
    """The distinct values, or `limit` of them spread over the sorted list (both extremes kept)."""
    distinct = list(dict.fromkeys(values))
    if len(distinct) <= limit:
        return distinct
    try:
        ordered = sorted(distinct)
    except TypeError:
        ordered = distinct
    step = (len(ordered) - 1) / (limit - 1)
    return [ordered[round(i * step)] for i in range(limit)]


class _Checker:
    def __init__(self, sweep: Sweep, files: PointFiles, scratch: Path) -> None:
        self.sweep = sweep
        self.files = files
        self.scratch = scratch
        self._scenarios: dict[tuple, str] = {}
        self._plants: dict[tuple, str] = {}

    def problem(self, point: Point) -> str:
        """'' when the point's scenario and plant file load, else the loader's message (each
        file is loaded once per distinct set of the values that change it)."""
        plant_keys = {a.key for a in self.sweep.axes if a.kind == "plant" or a.key == "scenario.plant"}
        s_key = tuple((k, v) for k, v in point.inputs.items() if k not in plant_keys)
        p_key = tuple((k, v) for k, v in point.inputs.items() if k in plant_keys)
        if s_key in self._scenarios and p_key in self._plants:
            return self._scenarios[s_key] or self._plants[p_key]
        folder = self.scratch / "point"
        try:
            scenario = write_files(self.files.build(point), folder)
        except TOMLKitError as exc:  # a plant file that is not TOML (tomllib would say the same)
            return f"a plant file is not valid TOML: {exc}"
        if s_key not in self._scenarios:
            try:
                R.load_checked(scenario)
                self._scenarios[s_key] = ""
            except ScenarioError as exc:
                self._scenarios[s_key] = str(exc).replace(f"{folder}/", "")
        if p_key not in self._plants:
            try:
                load_plant(folder / "plant.toml")
                self._plants[p_key] = ""
            except PlantConfigError as exc:
                self._plants[p_key] = str(exc).replace(f"{folder}/", "")
        return self._scenarios[s_key] or self._plants[p_key]

    def params_file(self, point: Point, k: int) -> Path:
        folder = self.scratch / f"params{k}"
        scenario = load_scenario(write_files(self.files.build(point), folder))
        return write_firmware_params(scenario, folder)


def _firmware_check(path: Path) -> str:
    """'' when `governor-fw params check` accepts the file, else its message."""
    done = subprocess.run([sys.executable, "-m", "governor_fw.cli", "params", "check", str(path)],
                          capture_output=True, text=True, timeout=120)
    if done.returncode == 0:
        return ""
    return (done.stderr.strip() or done.stdout.strip() or f"exit {done.returncode}").splitlines()[-1]


def _check_params(sweep: Sweep, checker: _Checker, points: list[Point]) -> None:
    axes = [a for a in sweep.axes if a.kind == "param"]
    if not axes:
        return
    cands = {a.key: _candidates([p.inputs[a.key] for p in points], PARAM_CANDIDATES) for a in axes}
    n = max(len(c) for c in cands.values())
    trials = [Point(index=-1, sample=0, inputs={k: c[i % len(c)] for k, c in cands.items()}) for i in range(n)]
    paths = [checker.params_file(p, i) for i, p in enumerate(trials)]
    with ThreadPoolExecutor(max_workers=4) as pool:
        answers = list(pool.map(_firmware_check, paths))
    for trial, path, msg in zip(trials, paths, answers):
        if not msg:
            continue
        text = msg.removeprefix("error: ")
        name = ""
        head, _, rest = text.partition(f"{path}:")
        line_text = rest.split(":", 1)[0]
        if line_text.isdigit():
            fields = path.read_text(encoding="utf-8").splitlines()[int(line_text) - 1].split()
            name = fields[0] if fields else ""
            text = rest.split(":", 1)[1].strip()
        axis = next((a for a in axes if a.target[0] == name), None)
        if axis is not None:
            raise SweepError(f"{sweep.path}:{axis.line}: axis {axis.key} = {trial.inputs[axis.key]!r}: "
                             f"the firmware refuses it (governor-fw params check: {text})")
        raise SweepError(f"{sweep.scenario}: the firmware refuses the parameters the base scenario boots with "
                         f"(governor-fw params check: {text})")


def check_sweep(sweep: Sweep, points: list[Point]) -> PointFiles:
    """Validate the base scenario and every point; returns the file builder. Raises SweepError."""
    try:
        R.load_checked(sweep.scenario)
    except ScenarioError as exc:
        raise SweepError(f"{exc} (the base scenario of {sweep.path}:{sweep.line_of_scenario})") from exc
    files = PointFiles(sweep)
    with tempfile.TemporaryDirectory(prefix="hil-sweep-check-") as tmp:
        checker = _Checker(sweep, files, Path(tmp))
        base = checker.problem(Point(index=-1, sample=0, inputs={}))
        if base:
            raise SweepError(f"{sweep.scenario}: the base scenario's plant file: {base}")
        for axis in sweep.axes:
            values = [p.inputs[axis.key] for p in points]
            if axis.is_random:
                values = _candidates(values, PARAM_CANDIDATES)
            for value in dict.fromkeys(values):
                msg = checker.problem(Point(index=-1, sample=0, inputs={axis.key: value}))
                if msg:
                    raise SweepError(f"{sweep.path}:{axis.line}: axis {axis.key} = {value!r}: {msg}")
        for point in points:
            msg = checker.problem(point)
            if msg:
                inputs = ", ".join(f"{k} = {v!r}" for k, v in point.inputs.items())
                raise SweepError(f"{sweep.path}:{sweep.line_of_axes}: point {point.index} ({inputs}): {msg}")
        _check_params(sweep, checker, points)
    return files
