"""A bench run's inputs: the scenario's files checked before any process starts, copied into the
run directory (scenario.toml, plant.toml, params_defaults.parm) and the parameter file the firmware
boots with (params.parm). DESIGN.md "Scenario files" and "Run directory"."""
from __future__ import annotations

import re
import subprocess
import tempfile
from pathlib import Path

from hil.bench import files
from hil.bench.commands import python_module
from hil.scenario import Scenario


def _rewrite_header_path(text: str, key: str, new: str) -> str:
    """Replace `key = "..."` inside [scenario] by a new value, on the same line (line numbers kept)."""
    lines = text.splitlines(keepends=True)
    in_head = False
    for i, line in enumerate(lines):
        s = line.strip()
        if s.startswith("["):
            in_head = s == "[scenario]"
            continue
        if in_head and re.match(rf"^\s*{key}\s*=", line):
            end = "\n" if line.endswith("\n") else ""
            lines[i] = f'{key} = "{new}"{end}'
    return "".join(lines)


def save_scenario_copy(scenario: Scenario, out: Path) -> None:
    """DIR/scenario.toml + the plant and parameter files it names, so `report` works on DIR alone
    (regular files only, copies never more readable than the originals: hil.bench.files)."""
    text = files.read_regular_text(scenario.path, "scenario")
    files.copy_input(scenario.plant, out / "plant.toml", "plant file")
    text = _rewrite_header_path(text, "plant", "plant.toml")
    if scenario.params is not None:
        files.copy_input(scenario.params, out / "params_defaults.parm", "parameter defaults file")
        text = _rewrite_header_path(text, "params", "params_defaults.parm")
    files.atomic_write_text(out / "scenario.toml", text)


def write_firmware_params(scenario: Scenario, out: Path) -> Path:
    """DIR/params.parm: the scenario's defaults file followed by its [param] overrides (what the firmware boots with)."""
    lines = [f"# firmware defaults for scenario {scenario.name}, written by hil-bench run"]
    overridden = set(scenario.param_overrides)
    if scenario.params is not None:
        lines.append(f"# from {scenario.params}")
        for raw in files.read_regular_text(scenario.params, "parameter defaults file").splitlines():
            fields = raw.split("#", 1)[0].replace(",", " ").split()
            if fields and fields[0] in overridden:
                continue  # the scenario's [param] value wins (a .parm may set a name only once)
            lines.append(raw)
    if scenario.param_overrides:
        lines.append(f"# [param] of {scenario.path.name}")
        for name, value in scenario.param_overrides.items():
            lines.append(f"{name} {value!r}")
    path = out / "params.parm"
    files.atomic_write_text(path, "\n".join(lines) + "\n")
    return path


def check_inputs(scenario: Scenario) -> None:
    """The files the scenario names, checked before any process starts or anything is written:
    regular UTF-8 files, the plant file loadable as a plant (PlantConfigError names the key)."""
    from hil.plant import load_plant
    files.read_regular_text(scenario.plant, "plant file")
    load_plant(scenario.plant)
    if scenario.params is not None:
        files.read_regular_text(scenario.params, "parameter defaults file")
    check_params(scenario)


def check_params(scenario: Scenario) -> None:
    """What the firmware boots with (the defaults file + [param], as params.parm will hold), checked
    by the firmware's own `governor-fw params check` at the scenario's period before anything
    starts: a refused parameter is one line and exit 2, not a firmware that exits at boot
    ("see firmware.log"). ValueError names the scenario's files."""
    if scenario.params is None and not scenario.param_overrides:
        return
    with tempfile.TemporaryDirectory(prefix="hil-params-") as tmp:
        path = write_firmware_params(scenario, Path(tmp))
        done = subprocess.run([*python_module("governor_fw.cli"), "params", "check", str(path),
                               "--period", repr(scenario.period)], capture_output=True, text=True, timeout=120)
    if done.returncode == 0:
        return
    text = (done.stderr.strip() or done.stdout.strip() or f"exit {done.returncode}").splitlines()[-1]
    text = text.removeprefix("error: ").replace(f"{path}: ", "").replace(str(path), "params.parm")
    where = scenario.params if scenario.params is not None else scenario.path
    raise ValueError(f"{where}: the firmware refuses these parameters (with the scenario's [param]; "
                     f"governor-fw params check): {text}")
