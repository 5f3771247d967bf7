#!/usr/bin/env python3
"""The PID kernels on emulated Cortex-M cores: build, run the golden vectors, check links and MISRA.

    python scripts/mcu.py test          (make test-mcu)
    python scripts/mcu.py misra         (only the MISRA C:2012 check)

``test`` cross-compiles every kernel build (double, float32, Q2.29
integer-only) with the bare-metal golden-vector runner
(``governor_fw/c/mcu/``) for two cores, runs each image under
``qemu-system-arm`` with semihosting (output and exit code), and fails on:

* any mismatch (the runner compares raw bit patterns: 64-bit double,
  32-bit float and Q2.29 words) or a runner that does not finish;
* a forbidden runtime helper (``arm-none-eabi-nm``): no floating-point
  helper (``__aeabi_d*``, ``__aeabi_f*``) and no libm in any fixed-point
  build, no ``__aeabi_lmul`` in the fixed-point M0 build, no double helper
  (``__aeabi_d*``) in the float32 M4F build;
* a MISRA C:2012 Required or Mandatory finding of cppcheck's misra addon on
  ``governor_fw/c/*.c`` (deviations: ``governor_fw/c/MISRA.md``).

The Debian packages (gcc-arm-none-eabi, qemu-system-arm, cppcheck) are
installed by ``make mcu-sysdeps``; this script only says which tool is
missing.  Images go to ``build/mcu/``.  The benchmark
(``benchmarks/bench_mcu.py``) builds and counts with the same functions.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CDIR = ROOT / "governor_fw" / "c"
MCU = CDIR / "mcu"
VECTORS = ROOT / "tests" / "golden" / "c"
BUILD = ROOT / "build" / "mcu"

TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-size", "qemu-system-arm")

# core -> compiler flags, QEMU machine, linker script.  QEMU 7.2's mps2 boards
# (an385 M3, an386 M4, an500 M7, an505 M33) take no other CPU; its Cortex-M0
# board is the BBC micro:bit (nRF51822: 256 KiB flash, 16 KiB RAM).
CORES = {
    "m4f": dict(cflags=["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"],
                machine="mps2-an386", ld="link_mps2.ld", title="Cortex-M4F (mps2-an386)"),
    "m0": dict(cflags=["-mcpu=cortex-m0", "-mthumb"],
               machine="microbit", ld="link_microbit.ld", title="Cortex-M0 (microbit)"),
}
# build (number format) -> kernel file, extra warnings
KERNELS = {
    "double": ("governor_pid.c", []),
    "float32": ("governor_pid_f32.c", ["-Wdouble-promotion"]),
    "fixed": ("governor_pid_q.c", []),
}
FORMS = ("positional", "incremental", "pseudo")
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-ffunction-sections", "-fdata-sections",
          "-Wall", "-Wextra", "-Werror"]
# the start-up code's own memcpy/memset must not be turned into calls to themselves
STARTUP_FLAGS = ["-fno-tree-loop-distribute-patterns"]
LDFLAGS = ["-nostdlib", "-Wl,--gc-sections"]
QEMU_TIMEOUT = 120

# -- the whole firmware (every governor_fw/c/*.c and gen/*.c) on the replay board ----------------
# One row per build: its defines and its forbidden-helper rule (link_violations' arithmetic); the
# golden frames it must send are app_vectors.py's header of that build (header_of); enabled False:
# not buildable here yet.
APP_BUILDS = {
    "double": dict(defs=[], rule="double", enabled=True),
    # the float32 build of the whole firmware (gfw_real_t = float); its frames are the host float32
    # build's (tests/golden/app_vectors.py BUILDS), not the Python's double ones
    "float32": dict(defs=["-DGFW_FLOAT32", "-Wdouble-promotion", "-Wfloat-conversion"], rule="app-float32",
                    enabled=True),
}
APP_SOURCES = sorted(CDIR.glob("*.c")) + sorted((CDIR / "gen").glob("*.c"))
# libm (sqrt, floor, ceil, rint, ldexp: exact in newlib) and what it needs from libc (errno)
APP_LIBS = ["-Wl,--start-group", "-lm", "-lc", "-lgcc", "-Wl,--end-group"]
# where the whole firmware runs per core: (machine, linker script, what it is), the core's own
# board first when the image fits its RAM (data + bss + APP_STACK), else the fallback. The double
# build's gfw_app_t alone is ~17 KiB: it does not fit the microbit's 16 KiB, so the M0 build runs
# on mps2-an385, a Cortex-M3 (ARMv7-M executes ARMv6-M code; the flags stay -mcpu=cortex-m0)
APP_STACK = 4 * 1024        # B kept for the stack when judging whether an image fits a RAM
APP_MACHINES = {
    "m4f": [("mps2-an386", "link_mps2.ld", "Cortex-M4F on mps2-an386", 4 << 20)],
    "m0": [("microbit", "link_microbit.ld", "Cortex-M0 on microbit", 16 << 10),
           ("mps2-an385", "link_mps2.ld",
            "Cortex-M0 build (-mcpu=cortex-m0, ARMv6-M code) on mps2-an385's Cortex-M3", 4 << 20)],
}

LIBM = {"floor", "floorf", "frexp", "frexpf", "ldexp", "ldexpf", "scalbn", "scalbnf", "sqrt",
        "sqrtf", "fabs", "fabsf", "modf", "pow", "exp", "log", "sin", "cos", "lrint", "round"}
FLOAT_HELPER = re.compile(r"^__aeabi_[df]|^__(add|sub|mul|div|fix|float|extend|trunc|cmp|eq|ne|lt|le|gt|ge|unord)[sd]f")
DOUBLE_HELPER = re.compile(r"^__aeabi_d|^__aeabi_[a-z0-9]*2d$|^__[a-z]+df[0-9]?$")
# the whole firmware's float32 build may call the float functions of libm (sqrtf, floorf: exact or
# correctly rounded in newlib), never their double versions
DOUBLE_LIBM = {"floor", "ceil", "rint", "sqrt", "ldexp", "frexp", "scalbn", "fabs", "modf", "pow", "exp",
               "log", "sin", "cos", "lrint", "round"}

# MISRA C:2012 (with amendments 1, 2) rules that are Advisory; every other rule
# cppcheck reports is Required or Mandatory and fails the check.
MISRA_ADVISORY = {
    "1.2", "2.3", "2.4", "2.5", "2.6", "2.7", "4.2", "5.9", "8.7", "8.9", "8.11", "8.13",
    "10.5", "11.4", "11.5", "12.1", "12.3", "12.4", "13.3", "13.4", "15.1", "15.4", "15.5",
    "17.5", "17.8", "18.4", "18.5", "19.2", "20.1", "20.5", "20.10", "21.12",
}


def missing_tools(tools=TOOLS) -> list[str]:
    return [t for t in tools if shutil.which(t) is None]


def _run(cmd: list, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)


def _checked(cmd: list) -> str:
    res = _run(cmd)
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))}\n{res.stdout}{res.stderr}")
    return res.stdout


def kernel_object(core: str, arith: str, defs=()) -> Path:
    """The kernel file of one build compiled for one core (what a port links)."""
    src, warn = KERNELS[arith]
    tag = "".join("_" + re.sub(r"\W", "", d) for d in defs)
    out = BUILD / core / f"{Path(src).stem}{tag}.o"
    out.parent.mkdir(parents=True, exist_ok=True)
    _checked(["arm-none-eabi-gcc", *CORES[core]["cflags"], *CFLAGS, *warn, *defs, f"-I{CDIR}",
              "-c", CDIR / src, "-o", out])
    return out


def runner_image(core: str, arith: str, form: str, bench_steps: int | None = None,
                 kernel_defs=(), kernel: Path | None = None) -> tuple[Path, list[Path]]:
    """ELF of the golden runner for one (core, build, form); returns it and our own objects
    (the kernel object first).  ``kernel``: link this object instead of the build's own."""
    c = CORES[core]
    tag = f"{arith}_{form}" + ("" if bench_steps is None else f"_bench{bench_steps}")
    tag += "".join("_" + re.sub(r"\W", "", d) for d in kernel_defs)
    if kernel is not None:
        tag += "_" + kernel.stem
    d = BUILD / core / tag
    d.mkdir(parents=True, exist_ok=True)
    flags = [*c["cflags"], *CFLAGS, f"-I{CDIR}", f"-I{MCU}", f"-I{VECTORS}"]
    defs = [f'-DGV_HEADER="pid_{form}_{arith}.h"']
    if bench_steps is not None:
        defs.append(f"-DGV_BENCH_STEPS={bench_steps}")
    kobj = kernel if kernel is not None else kernel_object(core, arith, kernel_defs)
    objs = [kobj, d / "golden_runner.o", d / "startup.o"]
    _checked(["arm-none-eabi-gcc", *flags, *defs, "-c", MCU / "golden_runner.c", "-o", objs[1]])
    _checked(["arm-none-eabi-gcc", *flags, *STARTUP_FLAGS, "-c", MCU / "startup.c", "-o", objs[2]])
    elf = d / "runner.elf"
    _checked(["arm-none-eabi-gcc", *c["cflags"], *LDFLAGS, f"-L{MCU}", "-T", c["ld"], *objs,
              "-lgcc", "-o", elf])
    return elf, objs


def firmware_objects(core: str, defs=()) -> list[Path]:
    """Every file of the firmware compiled for one core with a build's defines (two at a time)."""
    from concurrent.futures import ThreadPoolExecutor

    tag = "".join("_" + re.sub(r"\W", "", d) for d in defs)
    d = BUILD / core / f"firmware{tag}"
    d.mkdir(parents=True, exist_ok=True)
    flags = [*CORES[core]["cflags"], *CFLAGS, *defs, f"-I{CDIR}"]

    def one(src: Path) -> Path:
        out = d / f"{src.parent.name}_{src.stem}.o" if src.parent != CDIR else d / f"{src.stem}.o"
        _checked(["arm-none-eabi-gcc", *flags, "-c", src, "-o", out])
        return out

    with ThreadPoolExecutor(2) as pool:
        return list(pool.map(one, APP_SOURCES))


def app_image(core: str, build: str, bench: bool = False, header: Path | None = None,
              fw: list[Path] | None = None) -> tuple[Path, list[Path], list[Path], str]:
    """ELF of the replay runner with the whole firmware for one (core, build); returns it, the
    firmware's objects, the runner's own and the QEMU machine it runs on.  ``header``: golden
    frames other than the build's (a test's corrupted copy); ``fw``: objects already compiled."""
    row = APP_BUILDS[build]
    c = CORES[core]
    vectors = VECTORS if header is None else header.parent
    name = header_of(build) if header is None else header.name
    d = BUILD / core / f"app_{build}" / ("bench" if bench else "check")
    if header is not None:
        d = header.parent / f"app_{core}_{build}"
    d.mkdir(parents=True, exist_ok=True)
    fw = firmware_objects(core, row["defs"]) if fw is None else fw
    flags = [*c["cflags"], *CFLAGS, *row["defs"], f"-I{CDIR}", f"-I{MCU}", f"-I{vectors}",
             f'-DGA_HEADER="{name}"', f'-DGA_BUILD="{build}"', *(["-DGA_BENCH"] if bench else [])]
    own = [d / "app_runner.o", d / "startup.o"]
    _checked(["arm-none-eabi-gcc", *flags, "-c", MCU / "app_runner.c", "-o", own[0]])
    _checked(["arm-none-eabi-gcc", *c["cflags"], *CFLAGS, *STARTUP_FLAGS, f"-I{MCU}", "-c", MCU / "startup.c",
              "-o", own[1]])
    elf = d / "app.elf"

    def link(ld: str) -> None:
        _checked(["arm-none-eabi-gcc", *c["cflags"], *LDFLAGS, f"-L{MCU}", "-T", ld, *own, *fw, *APP_LIBS,
                  f"-Wl,-Map={elf.with_suffix('.map')}", "-o", elf])

    # linked for the largest board to measure it, then again for the first board whose RAM it fits
    largest = max(APP_MACHINES[core], key=lambda m: m[3])
    link(largest[1])
    board = app_board(core, elf)
    if board is not largest:
        link(board[1])
    return elf, fw, own, board[0]


def app_board(core: str, elf: Path) -> tuple:
    """The board an image runs on: the first of APP_MACHINES[core] whose RAM holds its data + bss +
    APP_STACK, else the largest."""
    boards = APP_MACHINES[core]
    ram = image_size(elf)["ram"] + APP_STACK
    return next((b for b in boards if ram <= b[3]), max(boards, key=lambda m: m[3]))


def image_size(elf: Path) -> dict[str, int]:
    """text, data, bss of an image (arm-none-eabi-size); flash = text + data, ram = data + bss."""
    text, data, bss = (int(x) for x in _checked(["arm-none-eabi-size", elf]).splitlines()[1].split()[:3])
    return dict(text=text, data=data, bss=bss, flash=text + data, ram=data + bss)


def qemu_cmd(core: str, elf: Path, extra=(), machine: str | None = None) -> list:
    return ["qemu-system-arm", "-machine", machine or CORES[core]["machine"], "-display", "none",
            "-monitor", "none", "-serial", "none", "-chardev", "stdio,id=semi",
            "-semihosting-config", "enable=on,target=native,chardev=semi", *extra, "-kernel", elf]


def run_image(core: str, elf: Path, extra=(), timeout: float = QEMU_TIMEOUT,
              machine: str | None = None) -> subprocess.CompletedProcess:
    try:
        return _run(qemu_cmd(core, elf, extra, machine), timeout=timeout, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as exc:
        return subprocess.CompletedProcess(exc.cmd, 124, exc.stdout or "",
                                           f"no exit within {timeout} s")


def defined_symbols(path: Path, types: str = "TtWw") -> dict[str, int]:
    """name -> size of every defined symbol of the given nm types (default: code) in a file."""
    out = {}
    for line in _checked(["arm-none-eabi-nm", "-S", "--defined-only", path]).splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in types:
            out[parts[3]] = int(parts[1], 16)
    return out


def undefined_symbols(path: Path) -> set[str]:
    return {line.split()[-1] for line in _checked(["arm-none-eabi-nm", "-u", path]).splitlines()
            if line.strip()}


def runtime_helpers(elf: Path, objs: list[Path]) -> list[str]:
    """Functions in the image that none of our objects defines: what libgcc brought in."""
    ours = set()
    for o in objs:
        ours |= set(defined_symbols(o, types="TtWwRrDdBb"))
    return sorted(set(defined_symbols(elf)) - ours)


def link_violations(core: str, arith: str, elf: Path, objs: list[Path], checked: int = 1) -> list[str]:
    """What the build may not link (checked on the image and on what objs[:checked] need: the
    kernel object, or every object of the whole firmware)."""
    names = set(defined_symbols(elf))
    for o in objs[:checked]:
        names |= undefined_symbols(o)
    bad = []
    if arith == "fixed":
        bad += [f"floating-point helper {n}" for n in sorted(names) if FLOAT_HELPER.search(n)]
        bad += [f"libm {n}" for n in sorted(names & LIBM)]
        if core == "m0" and "__aeabi_lmul" in names:
            bad.append("__aeabi_lmul (the ARMv6-M product should use 16-bit halves)")
    if arith == "float32" and core == "m4f":
        bad += [f"double helper {n}" for n in sorted(names) if DOUBLE_HELPER.search(n)]
    if arith == "app-float32":
        # no double operation of ours on any core, and on the M4F none in the image at all; on the
        # M0 libgcc's int64 -> float (__floatdisf, ARMv6-M) goes through double internally
        ours = set().union(*(undefined_symbols(o) for o in objs[:checked]))
        seen = names if core == "m4f" else ours
        bad += [f"double helper {n}" for n in sorted(seen) if DOUBLE_HELPER.search(n)]
        bad += [f"libm {n} (double)" for n in sorted(seen & DOUBLE_LIBM)]
    elif arith != "double":
        bad += [f"libm {n}" for n in sorted(names & LIBM) if f"libm {n}" not in bad]
    return bad


def misra_sources() -> list[Path]:
    return sorted(CDIR.glob("*.c"))


def misra_findings(sources=None) -> list[tuple[str, int, str]]:
    """(file, line, rule) of every cppcheck misra finding on the kernel files."""
    sources = misra_sources() if sources is None else sources
    res = _run(["cppcheck", "--addon=misra", "--std=c99", "--inline-suppr", "-q",
                "--template={file}:{line}:{id}", f"-I{CDIR}", *sources])
    out = []
    for line in (res.stdout + res.stderr).splitlines():
        m = re.match(r"^(.*):(\d+):misra-c2012-([0-9.]+)$", line.strip())
        if m:
            out.append((m.group(1), int(m.group(2)), m.group(3)))
    if res.returncode != 0 and not out:
        raise RuntimeError(f"cppcheck failed:\n{res.stdout}{res.stderr}")
    return out


def misra_required(findings) -> list[tuple[str, int, str]]:
    return [f for f in findings if f[2] not in MISRA_ADVISORY]


def check_misra() -> list[str]:
    findings = misra_findings()
    req = misra_required(findings)
    print(f"MISRA C:2012 (cppcheck misra addon) on {', '.join(p.name for p in misra_sources())}: "
          f"{len(findings)} findings, {len(req)} Required/Mandatory")
    return [f"MISRA {rule} (Required) at {Path(f).relative_to(ROOT) if Path(f).is_absolute() else f}:{line}"
            for f, line, rule in req]


def test_app(cores=tuple(CORES), builds=None) -> tuple[list[str], int]:
    """The whole firmware of every enabled build on every core against its golden frames."""
    failures, images = [], 0
    for build, row in APP_BUILDS.items():
        if builds is not None and build not in builds:
            continue
        if not row["enabled"]:
            print(f"skip app/{build}: not enabled in scripts/mcu.py APP_BUILDS (defines {' '.join(row['defs'])})")
            continue
        if not (VECTORS / header_of(build)).exists():
            failures.append(f"app/{build}: no golden frames tests/golden/c/{header_of(build)}")
            continue
        for core in cores:
            name = f"{core}/app/{build}"
            elf, fw, own, machine = app_image(core, build)
            size = image_size(elf)
            res = run_image(core, elf, machine=machine)
            images += 1
            last = (res.stdout.strip().splitlines() or ["(no output)"])[-1]
            ok = res.returncode == 0 and last.startswith("PASS ")
            print(f"{'ok  ' if ok else 'FAIL'} {name:28s} {last}")
            board = app_board(core, elf)
            print(f"     {board[2]}: flash {size['flash']} B, RAM {size['ram']} B (data + bss)"
                  f" + {APP_STACK} B stack")
            for other in APP_MACHINES[core]:
                if other[3] < size["ram"] + APP_STACK:
                    print(f"     does not fit {other[0]}'s {other[3]} B RAM: {size['ram']} B + {APP_STACK} B"
                          f" stack (gfw_app_t {defined_symbols(elf, 'bB').get('ga_app', 0)} B)")
            if not ok:
                failures.append(f"{name}: exit {res.returncode}\n{res.stdout}{res.stderr}")
            bad = link_violations(core, row["rule"], elf, fw, checked=len(fw))
            helpers = runtime_helpers(elf, fw + own)
            print(f"     {name} links: {' '.join(helpers) or 'no runtime helper'}")
            failures += [f"{name}: links {b}" for b in bad]
            if core == cores[0]:
                failures += corrupted_copy_fails(core, build, fw)
    return failures, images


def _app_vectors():
    """tests/golden/app_vectors.py, the golden frames' generator (it names each build's header)."""
    sys.path.insert(0, str(ROOT))
    from tests.golden import app_vectors

    return app_vectors


def header_of(build: str) -> str:
    """The golden frames' header of ``build``: the generator's name for it."""
    return _app_vectors().header_path(build).name


def corrupted_copy_fails(core: str, build: str, fw: list[Path]) -> list[str]:
    """The replay of a copy of the golden frames with one bit flipped (RPDO1 of tick 200) must fail,
    naming that tick: proof that the runner compares what the firmware sends."""
    app_vectors = _app_vectors()
    d = BUILD / core / f"app_{build}" / "corrupted"
    d.mkdir(parents=True, exist_ok=True)
    doc, _ = app_vectors.flip_bit(app_vectors.read_recording(build=build), 200)
    header = d / header_of(build)
    header.write_text(app_vectors.header_text(doc))
    elf, _, _, machine = app_image(core, build, header=header, fw=fw)
    res = run_image(core, elf, machine=machine)
    first = (res.stdout.splitlines() or ["(no output)"])[0]
    ok = res.returncode == 1 and first.startswith("FAIL tick 200: id 0x202 expected ")
    print(f"{'ok  ' if ok else 'FAIL'} {core}/app/{build} one flipped bit fails: {first}")
    return [] if ok else [f"{core}/app/{build}: a corrupted frame was not caught ({res.returncode}): {first}"]


def test(cores=tuple(CORES), ariths=tuple(KERNELS), forms=FORMS, misra: bool = True, app: bool = True) -> int:
    missing = missing_tools() + ([] if not misra or shutil.which("cppcheck") else ["cppcheck"])
    if missing:
        print(f"test-mcu: missing {', '.join(missing)} (make mcu-sysdeps installs them)", file=sys.stderr)
        return 2
    failures = []
    for core in cores:
        for arith in ariths:
            for form in forms:
                name = f"{core}/{arith}/{form}"
                elf, objs = runner_image(core, arith, form)
                res = run_image(core, elf)
                last = (res.stdout.strip().splitlines() or ["(no output)"])[-1]
                ok = res.returncode == 0 and last.startswith("PASS ")
                print(f"{'ok  ' if ok else 'FAIL'} {name:28s} {last}")
                if not ok:
                    failures.append(f"{name}: exit {res.returncode}\n{res.stdout}{res.stderr}")
                bad = link_violations(core, arith, elf, objs)
                if form == forms[0]:
                    needs = sorted(undefined_symbols(objs[0]))
                    print(f"     {core}/{arith} kernel needs: {' '.join(needs) or 'nothing'};"
                          f" image links: {' '.join(runtime_helpers(elf, objs)) or 'no runtime helper'}")
                failures += [f"{name}: links {b}" for b in bad]
    images = len(cores) * len(ariths) * len(forms)
    if app:
        app_failures, app_images = test_app(cores)
        failures += app_failures
        images += app_images
    if misra:
        failures += check_misra()
    for f in failures:
        print(f"FAIL {f}", file=sys.stderr)
    print(f"test-mcu: {'FAILED' if failures else 'passed'} ({images} images)")
    return 1 if failures else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("test", help="build, run on QEMU, check links and MISRA")
    t.add_argument("--core", choices=sorted(CORES), action="append")
    t.add_argument("--arith", choices=sorted(KERNELS), action="append")
    t.add_argument("--no-misra", action="store_true")
    t.add_argument("--no-app", action="store_true", help="only the kernels, not the whole firmware")
    sub.add_parser("misra", help="only the MISRA C:2012 check")
    ns = ap.parse_args(argv)
    if ns.cmd == "misra":
        if shutil.which("cppcheck") is None:
            print("misra: cppcheck missing (make mcu-sysdeps installs it)", file=sys.stderr)
            return 2
        bad = check_misra()
        for b in bad:
            print(f"FAIL {b}", file=sys.stderr)
        return 1 if bad else 0
    return test(tuple(ns.core or CORES), tuple(ns.arith or KERNELS), misra=not ns.no_misra, app=not ns.no_app)


if __name__ == "__main__":
    raise SystemExit(main())
