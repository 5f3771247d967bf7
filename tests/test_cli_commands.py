"""The three commands' command lines: argparse sub-commands, `--version` from the package's
metadata, an unknown sub-command an error naming it (exit 2), help on every option of every
sub-command and the exit codes in each parser's epilog."""
from __future__ import annotations

import argparse
import importlib
import subprocess
import sys
from importlib import metadata

import pytest

from governor_fw import cli as fw_cli
from hil.bench import cli as bench_cli
from hil.plant import cli as plant_cli

VERSION = metadata.version("hydro-governor-emulator")
COMMANDS = {"governor-fw": "governor_fw.cli", "hil-bench": "hil.bench.cli", "hil-plant": "hil.plant.cli"}
TABLES = {"governor-fw": fw_cli.SUBCOMMANDS, "hil-bench": bench_cli.SUBCOMMANDS, "hil-plant": plant_cli.SUBCOMMANDS}


def _run(module, *args):
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("prog", sorted(COMMANDS))
def test_version_unknown_subcommand_and_help(prog):
    done = _run(COMMANDS[prog], "--version")
    assert done.returncode == 0 and done.stdout.strip() == f"{prog} {VERSION}", done.stdout + done.stderr
    done = _run(COMMANDS[prog], "frobnicate", "--out", "x")
    assert done.returncode == 2
    assert "invalid choice: 'frobnicate'" in done.stderr and done.stderr.startswith(f"usage: {prog}")
    done = _run(COMMANDS[prog])
    assert done.returncode == 2 and "required: COMMAND" in done.stderr
    done = _run(COMMANDS[prog], "--help")
    assert done.returncode == 0 and "exit status" in done.stdout and "--version" in done.stdout
    assert all(name in done.stdout for name in TABLES[prog])


class _Parsed(Exception):
    """Raised instead of parsing: the sub-command built its parser."""


def _parsers(monkeypatch, module: str) -> list[argparse.ArgumentParser]:
    """The parser(s) a sub-command's main() builds (caught at parse time, nothing runs)."""
    built: list[argparse.ArgumentParser] = []

    def catch(self, *args, **kw):
        built.append(self)
        raise _Parsed

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", catch)
    monkeypatch.setattr(argparse.ArgumentParser, "parse_known_args", catch)
    with pytest.raises(_Parsed):
        importlib.import_module(module).main(["--help"])
    return built


def _undocumented(p: argparse.ArgumentParser, where: str) -> list[str]:
    missing = []
    for action in p._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                missing += _undocumented(sub, f"{where} {name}")
        elif not isinstance(action, (argparse._HelpAction, argparse._VersionAction)) and not action.help:
            missing.append(f"{where} {'/'.join(action.option_strings) or action.dest}")
    return missing


SUBS = [(prog, name, module) for prog, table in TABLES.items() for name, (module, _) in table.items()]


@pytest.mark.parametrize("prog, name, module", SUBS, ids=[f"{p} {n}" for p, n, _ in SUBS])
def test_every_option_has_help_and_the_exit_codes_are_in_the_epilog(monkeypatch, prog, name, module):
    parsers = _parsers(monkeypatch, module)
    assert parsers
    for p in parsers:
        assert _undocumented(p, f"{prog} {name}") == []
        assert p.epilog and "exit status" in p.epilog, f"{prog} {name}: no exit codes in the epilog"
