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
    return 0


if __name__ == "__main__":
    sys.exit(main())
