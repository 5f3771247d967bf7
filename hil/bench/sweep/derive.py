"""A point's input files: the base scenario, its plant file and its defaults file, with the
point's values written in.

The files keep the base's layout and comments (tomlkit); each swept value carries the
comment `swept: <sweep> point N`. The scenario names its plant and defaults files beside
it (`plant.toml`, `params_defaults.parm`), so the three files are a self-contained
input of `hil-bench run` (they travel to a Dask worker as text).
"""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import tomlkit

from hil.bench.sweep.spec import Point, Sweep, SweepError
from hil.scenario import load_scenario

SCENARIO_FILE = "scenario.toml"
PLANT_FILE = "plant.toml"
PARAMS_FILE = "params_defaults.parm"


class PointFiles:
    """Builds the input files of every point of a sweep from its base scenario."""

    def __init__(self, sweep: Sweep) -> None:
        self.sweep = sweep
        base = load_scenario(sweep.scenario)  # ScenarioError (file:line) for a bad base
        self.base = base
        self.scenario_text = sweep.scenario.read_text(encoding="utf-8")
        self.events = len(tomllib.loads(self.scenario_text).get("event", []))
        for axis in sweep.axes:
            if axis.kind == "event" and axis.target[0] >= self.events:
                raise SweepError(f"{sweep.path}:{axis.line}: axis {axis.key}: the base scenario "
                                 f"{sweep.scenario.name} has {self.events} [[event]] tables")
        self._texts: dict[Path, str] = {}
        # parsed documents, one per (file, set of swept keys): a point overwrites the same items
        # in place (tomlkit parses slowly; dumping is cheap)
        self._docs: dict[tuple, tomlkit.TOMLDocument] = {}

    def _doc(self, path: Path | None, text: str, keys: tuple[str, ...]) -> tomlkit.TOMLDocument:
        key = (path, keys)
        if key not in self._docs:
            self._docs[key] = tomlkit.parse(text)
        return self._docs[key]

    def _text(self, path: Path) -> str:
        if path not in self._texts:
            self._texts[path] = path.read_text(encoding="utf-8")
        return self._texts[path]

    def _swept(self, value: Any, point: Point) -> Any:
        item = tomlkit.item(value)
        item.comment(f"swept: {self.sweep.name} point {point.index}")
        return item

    def build(self, point: Point) -> dict[str, str]:
        """{file name: text} of the point's scenario, plant file and (if any) defaults file.

        An axis missing from point.inputs keeps the base's value (check.py tries one axis at a time)."""
        axes = [a for a in self.sweep.axes if a.key in point.inputs]
        plant_path = self.base.plant
        params_path = self.base.params
        for axis in axes:
            if axis.kind == "scenario" and axis.target[0] == "plant":
                plant_path = (self.sweep.path.parent / point.inputs[axis.key]).resolve()
            if axis.kind == "scenario" and axis.target[0] == "params":
                params_path = (self.sweep.path.parent / point.inputs[axis.key]).resolve()

        keys = tuple(a.key for a in axes)
        doc = self._doc(None, self.scenario_text, keys)
        head = doc["scenario"]
        for axis in axes:
            value = point.inputs[axis.key]
            if axis.kind == "scenario" and axis.target[0] not in ("plant", "params"):
                head[axis.target[0]] = self._swept(value, point)
            elif axis.kind == "event":
                doc["event"][axis.target[0]][axis.target[1]] = self._swept(value, point)
            elif axis.kind == "param":
                if "param" not in doc:
                    doc["param"] = tomlkit.table()
                doc["param"][axis.target[0]] = self._swept(value, point)
        head["plant"] = PLANT_FILE
        if params_path is not None:
            head["params"] = PARAMS_FILE
        inputs = ", ".join(f"{k} = {v!r}" for k, v in point.inputs.items())
        files = {SCENARIO_FILE: f"# sweep {self.sweep.name}, point {point.index}: {inputs}\n"
                                f"# written by hil-bench sweep from {self.sweep.scenario}\n" + tomlkit.dumps(doc)}

        plant = self._doc(plant_path, self._text(plant_path), keys)
        for axis in axes:
            if axis.kind != "plant":
                continue
            section, key = axis.target
            table = plant
            for part in section.split("."):
                if part not in table:
                    table[part] = tomlkit.table()
                table = table[part]
            table[key] = self._swept(point.inputs[axis.key], point)
        files[PLANT_FILE] = f"# sweep {self.sweep.name}, point {point.index}: from {plant_path}\n" + tomlkit.dumps(plant)
        if params_path is not None:
            files[PARAMS_FILE] = self._text(params_path)
        return files


def write_files(files: dict[str, str], folder: Path) -> Path:
    """Write a point's files into folder; returns the scenario's path."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")
    return folder / SCENARIO_FILE
