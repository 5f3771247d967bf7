"""Benchmark of one whole control-law tick in C (gfw_law_step, governor_fw/c/gfw_law.c) against
the Python one (GovernorLaw.step) in the same run.

The C law is compiled with the flags of the bit-exactness check (tests/support/c_build.py, -O2,
no FMA contraction) into a small host program that brings the law to grid power control the way
benchmarks/bench_law.py does (default configuration, start, no load, breaker closed in power
control) and times 15 x 20000 ticks with CLOCK_MONOTONIC; the Python figure is bench_law.py's for
the same operating point. Prints the medians per tick and their ratio, per regulation structure.

Run: .venv/bin/python benchmarks/bench_c_law.py
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_law import bench  # noqa: E402
from governor_fw.control.governor import ALGORITHM_NAMES  # noqa: E402
from tests.support.c_build import C_DIR, CFLAGS, LAW_SOURCES  # noqa: E402

N, REPEAT = 20000, 15

DRIVER = r"""#define _POSIX_C_SOURCE 199309L   /* clock_gettime under -std=c99 */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "gfw_law.h"

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    static gfw_law_t law;
    gfw_config_t cfg;
    gfw_law_inputs_t in = {0};
    const gfw_law_outputs_t *out = NULL;
    double us[%(repeat)d];
    double sink = 0.0;
    int k, r;
    (void)argc;
    gfw_config_defaults(&cfg);
    cfg.algorithm = atoi(argv[1]);
    if (gfw_law_init(&law, &cfg, NULL) != GFW_OK) { return 2; }
    in.speed_valid = in.grid_freq_valid = in.gate_valid = in.blade_valid = true;
    in.power_valid = in.head_valid = in.power_setpoint_valid = in.freq_setpoint_valid = true;
    in.grid_freq = 1.0; in.head = 1.02; in.power_setpoint = 0.5; in.freq_setpoint = 1.0;
    in.start_request = true;
    out = gfw_law_step(&law, &in);
    in.start_request = false;
    in.speed = 1.0;
    for (k = 0; k < 100; k++) { in.gate = gfw_law_step(&law, &in)->gate_cmd; }
    in.control_mode_request = GFW_CONTROL_POWER;
    in.breaker_closed = true;
    in.power = 0.5;
    for (k = 0; k < 200; k++) { in.gate = gfw_law_step(&law, &in)->gate_cmd; }
    if (law.out.mode != GFW_MODE_GRID_POWER) { return 3; }
    in.speed = 1.0003;
    in.grid_freq = 1.0003;
    for (r = 0; r < %(repeat)d; r++) {
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (k = 0; k < %(n)d; k++) { out = gfw_law_step(&law, &in); sink += out->gate_cmd; }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        us[r] = ((double)(t1.tv_sec - t0.tv_sec) * 1e6 + (double)(t1.tv_nsec - t0.tv_nsec) * 1e-3) / %(n)d;
    }
    qsort(us, %(repeat)d, sizeof us[0], cmp);
    printf("%%.4f %%g\n", us[%(repeat)d / 2], sink);
    return 0;
}
"""


def build(work: Path) -> Path:
    cc = shutil.which("cc")
    assert cc, "no C compiler 'cc'"
    drv = work / "bench_law_driver.c"
    drv.write_text(DRIVER % {"repeat": REPEAT, "n": N})
    exe = work / "bench_c_law"
    flags = [f for f in CFLAGS if f not in ("-shared", "-fPIC")]
    subprocess.run([cc, *flags, f"-I{C_DIR}", *[str(C_DIR / s) for s in LAW_SOURCES], str(drv), "-o", str(exe), "-lm"],
                   check=True)
    return exe


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        exe = build(Path(tmp))
        print(f"one law tick, grid power control, median of {REPEAT} x {N} ticks (C) / 15 x 2000 (Python)")
        for alg, name in enumerate(ALGORITHM_NAMES):
            c_us = float(subprocess.run([str(exe), str(alg)], check=True, capture_output=True,
                                        text=True).stdout.split()[0])
            py_us = bench(alg, True, False)
            print(f"  {name:<19s} C {c_us:7.3f} us   Python {py_us:6.1f} us   Python / C {py_us / c_us:6.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
