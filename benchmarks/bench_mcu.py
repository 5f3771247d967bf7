"""The PID kernels on emulated Cortex-M cores: flash, RAM, instructions per step, runtime helpers.

Per core (Cortex-M4F on QEMU mps2-an386, Cortex-M0 on QEMU microbit), per
build (double, float32, Q2.29 integer-only) and per form (positional,
incremental, pseudo-incremental):

* flash and static RAM of the kernel object (``arm-none-eabi-size``: text +
  data, data + bss) and RAM per instance (the caller-owned record);
* instructions per ``step`` call: the bare-metal runner built with
  ``GV_BENCH_STEPS`` runs N steps on the inputs of the first golden case
  under ``qemu-system-arm -singlestep -d exec,nochain`` (one translation
  block per instruction, one log line per executed instruction); the lines
  whose PC is in a kernel function or a runtime helper are counted for two
  N and the difference divided by the extra steps, so init and start-up
  drop out.  The share spent in runtime helpers (``__aeabi_*``...) is given
  too;
* which runtime helpers the kernel pulls in (none for the fixed-point
  build, no ``__aeabi_d*`` for the float32 build on the M4F).

Then the whole firmware (every build row of ``scripts/mcu.py`` APP_BUILDS
that is enabled, per core, on the replay board of ``make test-mcu``):

* flash and RAM per module: what the linker kept of each object (the map
  file, after ``--gc-sections``): code + constants, initialised data, bss;
  libgcc / libm / libc per archive; and the firmware's RAM, ``gfw_app_t``
  (the runner's one static instance);
* instructions per control-application cycle: the ``gfw_app_cycle`` call of
  each of the recorded ticks under ``qemu-system-arm -icount shift=6`` (the
  virtual clock advances 64 ns per instruction; the runner reads the mps2
  board's 25 MHz CMSDK timer around each call: 1.6 ticks per instruction;
  semihosting ``SYS_ELAPSED`` is host time in QEMU 7.2 and QEMU ships no TCG
  plugin in Debian), min / median / 90th percentile / max; they include
  the replay board's callbacks (the frame compare);
* which runtime helpers the image links.

Instruction counts are exact for QEMU's model (one per executed
instruction, conditional ones included), not cycles.  Skips with a message
when the Arm toolchain or QEMU is missing (``make mcu-sysdeps``).
"""

from __future__ import annotations

import collections
import importlib.util
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
N1, N2 = 20, 120


def _load_mcu():
    spec = importlib.util.spec_from_file_location("mcu_driver", ROOT / "scripts" / "mcu.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


mcu = _load_mcu()
TRACE = re.compile(r"^Trace \d+: 0x[0-9a-f]+ \[[0-9a-f]+/([0-9a-f]+)/[0-9a-f]+/[0-9a-f]+\] ?(\S*)")


def executed(core: str, elf: Path, log: Path) -> collections.Counter:
    """Executed instructions per function (QEMU exec trace, one instruction per block)."""
    res = mcu.run_image(core, elf, extra=["-singlestep", "-d", "exec,nochain", "-D", log])
    if res.returncode != 0 or "BENCH done" not in res.stdout:
        raise RuntimeError(f"{elf}: bench run failed ({res.returncode}): {res.stdout}{res.stderr}")
    counts: collections.Counter = collections.Counter()
    with open(log) as fh:
        for line in fh:
            m = TRACE.match(line)
            if m:
                counts[m.group(2) or "?"] += 1
    log.unlink()
    return counts


def measure(core: str, arith: str, form: str) -> dict:
    kernel = mcu.kernel_object(core, arith)
    size = mcu._checked(["arm-none-eabi-size", kernel]).splitlines()[1].split()
    text, data, bss = (int(x) for x in size[:3])
    kfuncs = set(mcu.defined_symbols(kernel))
    per_n = {}
    for n in (N1, N2):
        elf, objs = mcu.runner_image(core, arith, form, bench_steps=n)
        helpers = set(mcu.runtime_helpers(elf, objs))
        counts = executed(core, elf, elf.with_suffix(".log"))
        per_n[n] = (sum(v for k, v in counts.items() if k in kfuncs),
                    sum(v for k, v in counts.items() if k in helpers))
    record = mcu.defined_symbols(elf, types="bB").get("kernel", 0)
    k_insn = (per_n[N2][0] - per_n[N1][0]) / (N2 - N1)
    h_insn = (per_n[N2][1] - per_n[N1][1]) / (N2 - N1)
    linked = mcu.defined_symbols(elf)
    helper_flash = sum(s for name, s in linked.items() if name in helpers)
    form_flash = sum(s for name, s in linked.items() if name in kfuncs)
    return dict(flash=text + data, ram=data + bss, record=record, insn=k_insn + h_insn,
                form_flash=form_flash,
                helper_share=(h_insn / (k_insn + h_insn)) if k_insn + h_insn else 0.0,
                needs=sorted(mcu.undefined_symbols(kernel)), helpers=sorted(helpers),
                helper_flash=helper_flash)


# -icount shift=6: 64 virtual ns per instruction; the mps2 timer ticks every 40 ns (25 MHz), so
# 1.6 ticks per instruction: the count is exact to one instruction
ICOUNT_SHIFT = 6
TIMER_NS = 40
MAP_ONE = re.compile(r"^ (\.(?:text|rodata|data|bss)\S*)\s+0x[0-9a-f]+\s+0x([0-9a-f]+)\s+(\S+)$")
MAP_NAME = re.compile(r"^ (\.(?:text|rodata|data|bss)\S*)$")
MAP_REST = re.compile(r"^\s+0x[0-9a-f]+\s+0x([0-9a-f]+)\s+(\S+)$")


def linked_per_module(map_file: Path) -> dict[str, dict[str, int]]:
    """module -> {flash, data, bss}: the input sections the linker kept (after the memory map's
    heading), per object file, or per archive (libgcc.a, libm.a, libc.a) for the libraries."""
    out: dict[str, dict[str, int]] = {}
    name = None
    started = False
    for line in map_file.read_text().splitlines():
        if not started:
            started = line.startswith("Linker script and memory map")
            continue
        m = MAP_ONE.match(line)
        if m:
            sec, size, obj = m.groups()
        elif MAP_NAME.match(line):
            name = MAP_NAME.match(line).group(1)
            continue
        elif name is not None and MAP_REST.match(line):
            sec, (size, obj) = name, MAP_REST.match(line).groups()
        else:
            name = None
            continue
        name = None
        mod = re.sub(r"\(.*\)$", "", Path(obj).name) if "(" in obj else Path(obj).stem
        rec = out.setdefault(mod, {"flash": 0, "data": 0, "bss": 0})
        kind = "bss" if sec.startswith(".bss") else "data" if sec.startswith(".data") else "flash"
        rec[kind] += int(size, 16)
    return out


def measure_app(core: str, build: str) -> dict:
    elf, fw, own, machine = mcu.app_image(core, build, bench=True)
    if not machine.startswith("mps2-"):
        # gv_clock reads the mps2 board's timer (startup.c): no count on another board
        raise RuntimeError(f"{core}/{build} runs on {machine}: instructions are counted on the mps2 boards only")
    res = mcu.run_image(core, elf, extra=["-icount", f"shift={ICOUNT_SHIFT}"], machine=machine)
    line = next((x for x in res.stdout.splitlines() if x.startswith("BENCH ")), None)
    if res.returncode != 0 or line is None:
        raise RuntimeError(f"{elf}: bench run failed ({res.returncode}): {res.stdout}{res.stderr}")
    *ticks, kmax = (int(x) for x in line.split()[1:])
    lo, med, p90, hi = (round(t * TIMER_NS / 2 ** ICOUNT_SHIFT) for t in ticks)
    helpers = mcu.runtime_helpers(elf, fw + own)
    sizes = mcu.defined_symbols(elf, types="TtWwBbDdRr")
    return dict(machine=machine, size=mcu.image_size(elf), modules=linked_per_module(elf.with_suffix(".map")),
                insn=(lo, med, p90, hi, kmax), helpers=helpers, app=sizes.get("ga_app", 0),
                helper_flash=sum(sizes.get(h, 0) for h in helpers))


def main_app() -> None:
    print()
    print("the whole firmware on the replay board (scripts/mcu.py APP_BUILDS; make test-mcu's golden frames)")
    for build, row in mcu.APP_BUILDS.items():
        if not row["enabled"]:
            print(f"  {build}: not enabled (scripts/mcu.py APP_BUILDS)")
            continue
        results = {core: measure_app(core, build) for core in mcu.CORES}
        print(f"instructions per gfw_app_cycle call (QEMU -icount, {build}), over the recorded ticks:")
        print(f"  {'core':4s} {'machine':11s} {'min':>7s} {'median':>7s} {'p90':>7s} {'max':>9s} (tick) "
              f"{'flash B':>8s} {'RAM B':>6s} {'gfw_app_t':>9s}")
        for core, r in results.items():
            lo, med, p90, hi, kmax = r["insn"]
            print(f"  {core:4s} {r['machine']:11s} {lo:7d} {med:7d} {p90:7d} {hi:9d} ({kmax}) "
                  f"{r['size']['flash']:8d} {r['size']['ram']:6d} {r['app']:9d}", flush=True)
        mods = sorted({m for r in results.values() for m in r["modules"]})
        print(f"flash (code + constants + data) / RAM (data + bss) per module kept by the linker ({build}):")
        print("  " + f"{'module':22s}" + "".join(f" {c + ' flash':>10s} {c + ' RAM':>8s}" for c in results))
        for m in mods:
            cells = ""
            for r in results.values():
                rec = r["modules"].get(m, {"flash": 0, "data": 0, "bss": 0})
                cells += f" {rec['flash'] + rec['data']:10d} {rec['data'] + rec['bss']:8d}"
            print(f"  {m:22s}{cells}")
        print(f"runtime helpers the image links ({build}):")
        for core, r in results.items():
            print(f"  {core:4s} {len(r['helpers']):2d} ({r['helper_flash']} B): {' '.join(r['helpers'])}")


def main() -> int:
    missing = mcu.missing_tools()
    if missing:
        print(f"bench_mcu: skipped, missing {', '.join(missing)} (make mcu-sysdeps installs them)")
        return 0
    print(f"instructions per step: QEMU exec trace, ({N2} - {N1}) steps on the first golden case")
    print("flash: the kernel file (all three forms) / what one form links, helpers apart; "
          "RAM: static / per instance (the record)")
    print(f"{'core':4s} {'build':8s} {'form':12s} {'file B':>7s} {'form B':>7s} {'helpers B':>9s} "
          f"{'static':>6s} {'record':>6s} {'insn/step':>9s} {'in helpers':>10s}")
    needs = {}
    for core in mcu.CORES:
        for arith in mcu.KERNELS:
            for form in mcu.FORMS:
                r = measure(core, arith, form)
                needs[(core, arith)] = r["needs"]
                print(f"{core:4s} {arith:8s} {form:12s} {r['flash']:7d} {r['form_flash']:7d} "
                      f"{r['helper_flash']:9d} {r['ram']:6d} {r['record']:6d} {r['insn']:9.1f} "
                      f"{100 * r['helper_share']:9.1f}%", flush=True)
    print("runtime helpers each kernel file needs (arm-none-eabi-nm -u):")
    for (core, arith), names in needs.items():
        print(f"  {core:4s} {arith:8s} {len(names):2d}: {' '.join(names) or 'none'}")
    main_app()
    return 0


if __name__ == "__main__":
    sys.exit(main())
