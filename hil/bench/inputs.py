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


def _firmware_params(scenario: Scenario, values: dict[str, float],
                     origins: dict[str, str]) -> tuple[str, dict[int, str]]:
    """.parm text of the scenario's defaults file followed by ``values`` (its [param] table, or that
    table with the param events up to one of them), and {line of the text: where that line comes
    from, 'FILE:LINE'} so that the firmware's complaint about a line can name the scenario's."""
    lines = [f"# firmware defaults for scenario {scenario.name}, written by hil-bench run"]
    where: dict[int, str] = {}
    if scenario.params is not None:
        lines.append(f"# from {scenario.params}")
        text = files.read_regular_text(scenario.params, "parameter defaults file")
        for lineno, raw in enumerate(text.splitlines(), 1):
            fields = raw.split("#", 1)[0].replace(",", " ").split()
            if fields and fields[0] in values:
                continue  # the scenario's [param] value wins (a .parm may set a name only once)
            lines.append(raw)
            where[len(lines)] = f"{scenario.params}:{lineno}"
    if values:
        lines.append(f"# [param] of {scenario.path.name}")
        for name, value in values.items():
            lines.append(f"{name} {value!r}")
            where[len(lines)] = origins.get(name, str(scenario.path))
    return "\n".join(lines) + "\n", where


def write_firmware_params(scenario: Scenario, out: Path) -> Path:
    """DIR/params.parm: the scenario's defaults file followed by its [param] overrides (what the firmware boots with)."""
    origins = {name: f"{scenario.path}:{line}" for name, line in scenario.param_lines.items()}
    text, _ = _firmware_params(scenario, scenario.param_overrides, origins)
    path = out / "params.parm"
    files.atomic_write_text(path, text)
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
    """Every parameter value the firmware is to take, checked by the firmware's own `governor-fw
    params check` at the scenario's period before anything starts (names, ranges, enum values,
    the table's cross rules and the control law's rules; the bench knows no parameter table of its
    own, the firmware and the bench never import each other): what it boots with (the defaults
    file + [param], as params.parm will hold) and, after each `param` event, that set with the
    events so far applied (what the firmware's PARAM_SET will be asked to take). A refused value is
    one line naming the scenario's line (or the defaults file's), ValueError, exit 2; not a firmware
    that exits at boot ("see firmware.log") nor a PARAM_SET refused in the middle of the run."""
    events = [e for e in scenario.firmware_events() if e.action == "param"]
    if scenario.params is None and not scenario.param_overrides and not events:
        return
    origins = {name: f"{scenario.path}:{line}" for name, line in scenario.param_lines.items()}
    values = dict(scenario.param_overrides)
    sets = [(_firmware_params(scenario, values, origins), None)]
    for e in events:
        name = e.fields["name"]
        values = {**values, name: e.value}
        origins = {**origins, name: f"{scenario.path}:{e.line}"}
        sets.append((_firmware_params(scenario, values, origins), e))
    with tempfile.TemporaryDirectory(prefix="hil-params-") as tmp:
        paths = [Path(tmp) / f"params_{i}.parm" for i in range(len(sets))]
        for path, ((text, _), _) in zip(paths, sets):
            path.write_text(text, encoding="utf-8")
        done = subprocess.run([*python_module("governor_fw.cli"), "params", "check", *map(str, paths),
                               "--period", repr(scenario.period)], capture_output=True, text=True, timeout=120)
    if done.returncode == 0:
        return
    said = done.stderr.strip() or done.stdout.strip() or f"exit {done.returncode}"
    for line in said.splitlines():
        line = line.removeprefix("error: ")
        for path, ((_, where), event) in zip(paths, sets):
            if line.startswith(f"{path}:"):
                raise ValueError(_refusal(scenario, line[len(str(path)) + 1:].strip(), where, event))
    raise ValueError(f"{scenario.path}: the firmware refuses these parameters (governor-fw params check): "
                     f"{said.splitlines()[-1]}")


def _refusal(scenario: Scenario, said: str, where: dict[int, str], event) -> str:
    """The firmware's complaint about one checked set (``said``: 'LINE: reason' or 'reason'), at the
    line of the scenario (or of its defaults file) it comes from."""
    head, _, rest = said.partition(": ")
    if head.isdigit() and int(head) in where:
        origin, reason = where[int(head)], rest
        if origin.startswith(f"{scenario.path}:"):
            what = f"param event {event.fields['name']}" if event is not None and origin == f"{scenario.path}:{event.line}" \
                else "[param]"
            if what == "[param]":
                return f"{origin}: [param]: the firmware refuses these parameters: {reason}"
            return f"{origin}: {what} = {event.value!r}: the firmware would refuse it: {reason}"
        return f"{origin}: the firmware refuses these parameters (the scenario's defaults file): {reason}"
    # a rule over several parameters (GATE_MIN < GATE_MAX, the law's rules): no line of its own
    if event is not None:
        return (f"{scenario.path}:{event.line}: param event {event.fields['name']} = {event.value!r}: the firmware "
                f"would refuse it: {said}")
    named = [n for n in scenario.param_overrides if n in said] or list(scenario.param_overrides)
    if named:   # the rule may name none of them (the law's rules name its fields): the table's first line
        line = scenario.param_lines.get(named[0], 1)
        return f"{scenario.path}:{line}: [param]: the firmware refuses these parameters: {said}"
    where_file = scenario.params if scenario.params is not None else scenario.path
    return f"{where_file}: the firmware refuses these parameters (with the scenario's [param]): {said}"
