"""The rooms and what each may import (docs/DESIGN.md "Rooms"), checked on the source: the plant
and the firmware never import each other; the control law is pure; only kernel/ knows time; only
hal/ touches the CAN bus; each firmware room imports only the rooms below it."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# firmware room -> the governor_fw rooms it may import (besides itself)
FIRMWARE_ROOMS = {
    "control": set(),                                   # the pure law: nothing of the firmware's
    "kernel": set(),                                    # time, interrupts, watchdog, mailbox
    "hal": {"kernel"},                                  # drivers: the bus, A/D, D/A, DI/DO
    "params": {"control"},                              # the parameter table, EEPROM, boot
    "snapshot": set(),
    "trace": set(),
    "settings": {"kernel", "params"},
    "supervision": {"hal", "kernel", "params"},
    "telemetry": {"control", "hal", "params", "snapshot"},
    "app": {"control", "hal", "kernel", "params", "settings", "snapshot", "supervision", "telemetry", "trace"},
    # the ctypes core: the C application behind the Python super-loop (governor-fw run --core c)
    "core_c": {"app", "control", "hal", "kernel", "params", "settings", "snapshot", "telemetry", "trace"},
    "run_cli": {"app", "control", "core_c", "hal", "kernel", "params", "settings", "telemetry"},
    "cli": set(),                                       # routes by module name only
}
# what a room may not import at all, whatever the room table says
IMPURE = {"time", "socket", "threading", "can", "os", "sys", "pymavlink", "signal", "select"}
TIME_OWNERS = {"kernel"}
# the one exception: MAVLink signing stamps are wall time by protocol
TIME_EXCEPTIONS = {"governor_fw/telemetry/udp.py"}
BUS_OWNERS = {"hal"}
THREAD_OWNERS = {"kernel", "hal"}

# hil room -> the hil rooms it may import
HIL_ROOMS = {
    "plant": {"cli"},
    "node": {"plant", "scenario", "netns", "bus_names", "cli"},
    "bench": {"plant", "scenario", "netns", "bus_names", "mavlink_relay", "cli", "node"},
    "ident": {"bench", "plant", "scenario", "netns", "bus_names", "mavlink_relay", "cli"},
}


def _imports(path: Path, root: Path) -> list[tuple[int, str]]:
    """(line, dotted module) of every import in ``path``, relative imports resolved."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = ".".join(path.relative_to(root).with_suffix("").parts[:-1])
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((node.lineno, mod))
    return out


def _room(path: Path, top: Path) -> str:
    return path.relative_to(top).with_suffix("").parts[0]


def violations(top: str, root: Path = ROOT) -> list[str]:
    """Every import under ``top`` (governor_fw or hil) that breaks a rule, as 'file:line: why'."""
    bad = []
    for path in sorted((root / top).rglob("*.py")):
        room = _room(path, root / top)
        rel = path.relative_to(root).as_posix()
        for line, mod in _imports(path, root):
            parts = mod.split(".")
            where = f"{rel}:{line}: {room} imports {mod}"
            if top == "governor_fw":
                if parts[0] == "hil":
                    bad.append(f"{where} (the firmware never imports the plant)")
                elif parts[0] == "governor_fw" and len(parts) > 1 and parts[1] != room \
                        and parts[1] not in FIRMWARE_ROOMS.get(room, set()):
                    bad.append(f"{where} (not a room {room} may use)")
                elif room == "control" and parts[0] in IMPURE:
                    bad.append(f"{where} (the control law is pure)")
                elif parts[0] == "time" and room not in TIME_OWNERS and rel not in TIME_EXCEPTIONS:
                    bad.append(f"{where} (only kernel/ knows time)")
                elif parts[0] == "can" and room not in BUS_OWNERS:
                    bad.append(f"{where} (only hal/ touches the bus)")
                elif parts[0] == "threading" and room not in THREAD_OWNERS:
                    bad.append(f"{where} (threads are the kernel's and the drivers')")
            else:
                if parts[0] == "governor_fw":
                    bad.append(f"{where} (the plant never imports the firmware)")
                elif parts[0] == "hil" and len(parts) > 1 and room in HIL_ROOMS and parts[1] != room \
                        and parts[1] not in HIL_ROOMS[room]:
                    bad.append(f"{where} (not a room {room} may use)")
    return bad


def test_every_firmware_module_is_in_a_room_of_the_table():
    rooms = {_room(p, ROOT / "governor_fw") for p in (ROOT / "governor_fw").rglob("*.py")} - {"__init__", "__main__"}
    assert rooms <= set(FIRMWARE_ROOMS), f"rooms without a rule: {sorted(rooms - set(FIRMWARE_ROOMS))}"


@pytest.mark.parametrize("top", ["governor_fw", "hil"])
def test_no_import_breaks_the_room_rules(top):
    assert violations(top) == []


def test_a_broken_rule_is_reported(tmp_path):
    """The checker itself: a law module importing time and the bus, a kernel module importing
    hal, a firmware module importing the plant."""
    fake = tmp_path / "governor_fw"
    (fake / "control").mkdir(parents=True)
    (fake / "kernel").mkdir()
    (fake / "control" / "law.py").write_text("import time\nfrom governor_fw.hal import codec\n")
    (fake / "kernel" / "pit.py").write_text("from ..hal.inputs import InputImage\nimport hil.node\n")
    got = violations("governor_fw", tmp_path)
    assert [g.split(": ", 1)[1] for g in got] == [
        "control imports time (the control law is pure)",
        "control imports governor_fw.hal (not a room control may use)",
        "kernel imports governor_fw.hal.inputs (not a room kernel may use)",
        "kernel imports hil.node (the firmware never imports the plant)",
    ]


def test_test_helpers_live_in_tests_support_never_in_a_test_file(tmp_path):
    """Helpers shared by test files and benchmarks are in tests/support/ (docs/CONTRIBUTING.md):
    nothing imports a ``tests.test_*`` module."""
    def test_module_imports(path: Path) -> list[str]:
        out = []
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                out += [f"{node.lineno}: {a.name}" for a in node.names if a.name.startswith("tests.test_")]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                mod = node.module or ""
                if mod.startswith("tests.test_"):
                    out.append(f"{node.lineno}: {mod}")
                elif mod == "tests":
                    out += [f"{node.lineno}: tests.{a.name}" for a in node.names if a.name.startswith("test_")]
        return out
    bad = [f"{p.relative_to(ROOT)}:{hit}" for top in ("tests", "benchmarks", "scripts")
           for p in sorted((ROOT / top).rglob("*.py")) for hit in test_module_imports(p)]
    assert bad == []
    probe = tmp_path / "probe.py"
    probe.write_text("from tests.test_law_unit import X\nfrom tests import test_kernel_runtime\n")
    assert test_module_imports(probe) == ["1: tests.test_law_unit", "2: tests.test_kernel_runtime"]
