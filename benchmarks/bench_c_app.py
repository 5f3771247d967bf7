"""Benchmark of one control-application cycle in C (governor_fw/c/gfw_app.c) against the Python one
(governor_fw/app.py Firmware) in the same run: the control task (inputs latched -> supervision ->
law -> D/A, DO, RPDO1/RPDO2) and the whole cycle (SYNC and the input window, control task,
background), median per tick.

Both run the same ticks with the same frames, without a bus (the path the firmware itself costs,
as bench_loop_virtual.py's "no bus" case): lockstep, T = 20 ms, the parameters of
configs/params/default.parm, the I/O node's TPDO1..4 of tick k handed to the receive ISR while the
cycle waits for them (the unit at rated speed, a start request held: the law leaves standstill
and regulates at no load), transmit into a sink that keeps the last frame of each identifier.

* C: a small host program built with the flags of the bit-exactness check (tests/support/c_build.py,
  -O2, no FMA contraction) over every C file of the firmware, with a HAL in C (gfw_hal_t: the frame
  sink, CLOCK_MONOTONIC, the injection in wait_wake, no critical section to take); it times
  gfw_app_control_task and gfw_app_cycle per tick with CLOCK_MONOTONIC.
* Python: Firmware with the same parameters on a bus without wires that answers SYNC(k) with the
  same frames, handed to the receive ISR from the polled wait; Firmware.control_task and
  Firmware.cycle timed per tick (perf_counter_ns).
* --core c: the same with CoreCFirmware (governor_fw/core_c/), the C cycle through ctypes on the
  Python super-loop and drivers, what `governor-fw run --core c` runs; its cycle timed the same way.

The RPDO1 and RPDO2 of the last tick of all three are printed side by side (the same inputs give the
same frames: the C application is the Python one). The C program then runs as many ticks again
through gfw_app_cycle, the cycle as the application runs it, which is the C cycle figure. Prints medians, their ratio and the load average.

Run: .venv/bin/python benchmarks/bench_c_app.py [--ticks 4000]
"""
from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import can

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.bench_loop_virtual import NullBus  # noqa: E402
from governor_fw.app import Firmware, FirmwareSettings  # noqa: E402
from governor_fw.control.governor import GovernorLaw  # noqa: E402
from governor_fw.core_c.firmware import CoreCFirmware  # noqa: E402
from governor_fw.hal import codec  # noqa: E402
from governor_fw.hal.input_wait import ReceiveMode  # noqa: E402
from governor_fw.kernel import IRQ_CAN_RX  # noqa: E402
from governor_fw.params import ParamStore  # noqa: E402
from governor_fw.run_cli import build_config  # noqa: E402
from tests.support.c_build import C_DIR, CFLAGS  # noqa: E402

PARM = ROOT / "configs" / "params" / "default.parm"
PERIOD = 0.02
WARMUP = 100                 # ticks left out of the medians (start-up, first allocations)
DI_START, DI_SERVO_LOCK_RELEASED = 0x04, 0x20    # gfw_dio.h GFW_DI_START, GFW_DI_SERVO_LOCK_RELEASED
RATED_COUNT = 200_000        # frequency capture at rated speed (10 MHz / 50 Hz)


def frames(k: int) -> list[tuple[int, bytes]]:
    """The I/O node's TPDO1..4 of tick k (the payloads both sides get)."""
    bufs = {cid: bytearray(n) for cid, n in ((codec.ID_TPDO1, 8), (codec.ID_TPDO2, 8), (codec.ID_TPDO3, 8),
                                             (codec.ID_TPDO4, 6))}
    codec.pack_tpdo1(bufs[codec.ID_TPDO1], k, 10923, 10923, 10923)
    codec.pack_tpdo2(bufs[codec.ID_TPDO2], k, RATED_COUNT, 29127)
    codec.pack_tpdo3(bufs[codec.ID_TPDO3], k, RATED_COUNT, DI_START | DI_SERVO_LOCK_RELEASED, 0)
    codec.pack_tpdo4(bufs[codec.ID_TPDO4], k, 0, 32768)
    return [(cid, bytes(b)) for cid, b in bufs.items()]


# -- Python ---------------------------------------------------------------------------------------

class AnsweringBus(NullBus):
    """A bus without wires: keeps the last payload sent per identifier, and answers SYNC(k) with the
    I/O node's TPDO1..4 of k, which the firmware's polled wait hands to its receive ISR."""

    def __init__(self) -> None:
        super().__init__()
        self.last: dict[int, bytes] = {}
        self.pending: list[can.Message] = []
        # one reusable message per TPDO, only its tick tag rewritten per tick (as the C driver does)
        self._answer = [can.Message(arbitration_id=cid, is_extended_id=False, data=bytearray(p))
                        for cid, p in frames(0)]

    def send(self, msg, timeout=None) -> None:
        self.last[msg.arbitration_id] = bytes(msg.data)
        if msg.arbitration_id == codec.ID_SYNC:
            tag = codec.SYNC.unpack_from(msg.data)[0] & codec.TICK_MASK
            for m in self._answer:
                m.data[0], m.data[1] = tag & 0xFF, tag >> 8
            self.pending = self._answer


def python_run(ticks: int, core: str) -> tuple[list[int], list[int], dict[int, bytes]]:
    """(control task ns per tick, cycle ns per tick, last payloads) of the firmware with the Python
    application (core "python": Firmware) or the C one through ctypes (core "c": CoreCFirmware,
    `governor-fw run --core c`; its control task runs inside the C cycle: no figure of its own)."""
    bus = AnsweringBus()
    store = ParamStore.boot(None, str(PARM))

    def deliver(timeout=0.0):
        pending, bus.pending = bus.pending, []
        for m in pending:
            fw.pic.request(IRQ_CAN_RX, m)

    s = FirmwareSettings(ticks=ticks)
    s.watchdog_timeout = 5.0     # throughput, not supervision: a stall of the shared machine must not trip it
    config = build_config(store, PERIOD)
    if core == "python":
        fw = Firmware(s, bus, GovernorLaw(config), store=store, receive=ReceiveMode.SINGLE_THREAD, poll=deliver)
    else:
        fw = CoreCFirmware(s, bus, config, store=store, receive=ReceiveMode.SINGLE_THREAD, poll=deliver)
    task_ns: list[int] = []
    cycle_ns: list[int] = []
    cycle = fw.cycle

    def timed_cycle(k, next_tick=-1):
        t0 = time.perf_counter_ns()
        cycle(k, next_tick)
        cycle_ns.append(time.perf_counter_ns() - t0)

    fw.cycle = timed_cycle
    if core == "python":
        control_task = fw.control_task

        def timed_task(k):
            t0 = time.perf_counter_ns()
            control_task(k)
            task_ns.append(time.perf_counter_ns() - t0)

        fw.control_task = timed_task
    fw.boot()
    try:
        fw.run()
    finally:
        fw.shutdown()
    assert fw.ticks_run == ticks and fw.faults == 0, (fw.ticks_run, hex(fw.faults))
    return task_ns, cycle_ns, bus.last


# -- C ------------------------------------------------------------------------------------------------

DRIVER = r"""#define _POSIX_C_SOURCE 199309L   /* clock_gettime under -std=c99 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "gfw_app.h"

static const double PARAM_VALUES[GFW_PARAM_COUNT] = { %(values)s };
static const uint32_t TPDO_ID[4] = { %(ids)s };
static const uint8_t TPDO_LEN[4] = { %(lens)s };
static const uint8_t TPDO_DATA[4][8] = { %(data)s };

typedef struct {
    gfw_app_t *app;
    int64_t answered;      /* tick whose frames went in */
    uint8_t last[2][8];    /* RPDO1, RPDO2 */
    uint8_t last_len[2];
} board_t;

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static bool can_send(void *ctx, const gfw_can_frame_t *f)
{
    board_t *b = ctx;
    int i = (f->id == %(rpdo1)du) ? 0 : ((f->id == %(rpdo2)du) ? 1 : -1);
    if (i >= 0) { memcpy(b->last[i], f->data, f->dlc); b->last_len[i] = f->dlc; }
    return true;
}
static uint32_t can_flush(void *ctx) { (void)ctx; return 0U; }
static void counters(void *ctx, gfw_hal_counters_t *o) { (void)ctx; memset(o, 0, sizeof *o); }
static double wall_now(void *ctx) { (void)ctx; return now_s(); }
static bool wait_wake(void *ctx, double timeout)
{
    board_t *b = ctx;
    (void)timeout;
    /* the I/O node's answer to SYNC(k), once, into the open window of k (a wait before the window
     * opens -- the drain at the start of the tick -- gets nothing, as on the bus) */
    const gfw_inputs_t *img = &b->app->inputs;
    if (img->open && (img->k != b->answered)) {
        int i;
        b->answered = img->k;
        for (i = 0; i < 4; i++) {
            uint8_t d[8];
            memcpy(d, TPDO_DATA[i], 8);
            d[0] = (uint8_t)(img->k & 0xFF);
            d[1] = (uint8_t)((img->k >> 8) & 0xFF);
            (void)gfw_app_rx(b->app, TPDO_ID[i], d, TPDO_LEN[i]);
        }
    }
    return true;
}
static void wake(void *ctx) { (void)ctx; }
static uint32_t critical_enter(void *ctx) { (void)ctx; return 0U; }
static void critical_exit(void *ctx, uint32_t s) { (void)ctx; (void)s; }
static bool di_read(void *ctx, uint8_t *a, uint8_t *c) { (void)ctx; (void)a; (void)c; return false; }
static void do_write(void *ctx, uint8_t bits) { (void)ctx; (void)bits; }
static bool timer_start(void *ctx, double p) { (void)ctx; (void)p; return false; }
static void timer_stop(void *ctx) { (void)ctx; }
static void kick(void *ctx) { (void)ctx; }
static gfw_nv_status_t nv_read(void *ctx, uint8_t *buf, uint32_t cap, uint32_t *len)
{ (void)ctx; (void)buf; (void)cap; *len = 0U; return GFW_NV_MISSING; }
static bool nv_write(void *ctx, const uint8_t *img, uint32_t len, bool move_bad)
{ (void)ctx; (void)img; (void)len; (void)move_bad; return false; }

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    static gfw_app_t app;
    static board_t board;
    static gfw_hal_t hal;
    gfw_params_t params;
    gfw_app_cfg_t cfg;
    gfw_app_error_t err;
    int64_t k, n = atoll(argv[1]), i;
    uint8_t last[2][8];
    uint8_t last_len[2];
    double *task = malloc(sizeof(double) * (size_t)n), *cycle = malloc(sizeof(double) * (size_t)n);
    (void)argc;
    memset(&hal, 0, sizeof hal);
    hal.ctx = &board;
    hal.can_send = can_send; hal.can_flush = can_flush; hal.counters = counters; hal.wall_now = wall_now;
    hal.wait_wake = wait_wake; hal.wake = wake; hal.critical_enter = critical_enter;
    hal.critical_exit = critical_exit; hal.di_read = di_read; hal.do_write = do_write;
    hal.watchdog_timer_start = timer_start; hal.watchdog_timer_stop = timer_stop; hal.watchdog_kick = kick;
    hal.nv_read = nv_read; hal.nv_write = nv_write;
    if (gfw_params_defaults(&params) != GFW_OK) { return 2; }
    memcpy(params.value, PARAM_VALUES, sizeof PARAM_VALUES);
    memset(&cfg, 0, sizeof cfg);
    cfg.period = %(period)r; cfg.mode = GFW_APP_LOCKSTEP; cfg.plant_timeout = %(plant_timeout)r;
    cfg.heartbeat_period = %(heartbeat_period)r; cfg.watchdog_timeout = 5.0; cfg.boot_wait = 0.0;
    if (gfw_app_init(&app, &cfg, &hal, &params, &err) != GFW_OK) {
        char text[128];
        gfw_app_error_text(&err, text, sizeof text);
        fprintf(stderr, "gfw_app_init: %%s\n", text);
        return 3;
    }
    board.app = &app;
    board.answered = -1;
    gfw_app_boot(&app);
    for (k = 0; k < n; k++) {                 /* the cycle's phases, the control task timed */
        double t0, t1, t2;
        t0 = now_s();
        gfw_app_start_tick(&app, k);
        gfw_app_wait_inputs(&app);
        t1 = now_s();
        gfw_app_control_task(&app, k);
        t2 = now_s();
        gfw_app_background(&app, k);
        task[k] = (t2 - t1) * 1e6;
        cycle[k] = (now_s() - t0) * 1e6;
    }
    memcpy(last, board.last, sizeof last);    /* the frames of tick n - 1 (the Python run's last) */
    memcpy(last_len, board.last_len, sizeof last_len);
    for (k = 0; k < n; k++) {                 /* the whole cycle as the application runs it */
        double t0;
        t0 = now_s();
        gfw_app_cycle(&app, n + k, -1);
        cycle[k] = (now_s() - t0) * 1e6;
    }
    qsort(task + %(warmup)d, (size_t)(n - %(warmup)d), sizeof task[0], cmp);
    qsort(cycle + %(warmup)d, (size_t)(n - %(warmup)d), sizeof cycle[0], cmp);
    printf("%%.4f %%.4f", task[%(warmup)d + (n - %(warmup)d) / 2], cycle[%(warmup)d + (n - %(warmup)d) / 2]);
    for (i = 0; i < 2; i++) {
        int j;
        printf(" ");
        for (j = 0; j < last_len[i]; j++) { printf("%%02x", last[i][j]); }
    }
    printf("\n");
    gfw_app_shutdown(&app);
    free(task);
    free(cycle);
    return 0;
}
"""


def c_available() -> bool:
    return (C_DIR / "gfw_app.c").is_file() and (C_DIR / "gfw_mapping.c").is_file()


def build_driver(work: Path, store: ParamStore) -> Path:
    cc = shutil.which("cc")
    assert cc, "no C compiler 'cc'"
    tp = frames(0)
    s = FirmwareSettings()
    src = DRIVER % {
        "values": ", ".join(repr(float(v)) for v in store.values),
        "ids": ", ".join(f"{cid}u" for cid, _ in tp),
        "lens": ", ".join(str(len(p)) for _, p in tp),
        "data": ", ".join("{" + ", ".join(str(b) for b in p.ljust(8, b"\0")) + "}" for _, p in tp),
        "rpdo1": codec.ID_RPDO1, "rpdo2": codec.ID_RPDO2, "period": PERIOD,
        "plant_timeout": s.plant_timeout, "heartbeat_period": s.heartbeat_period, "warmup": WARMUP}
    drv = work / "bench_app_driver.c"
    drv.write_text(src)
    exe = work / "bench_c_app"
    flags = [f for f in CFLAGS if f not in ("-shared", "-fPIC")]
    sources = sorted(C_DIR.glob("*.c")) + sorted((C_DIR / "gen").glob("*.c"))
    subprocess.run([cc, *flags, f"-I{C_DIR}", *map(str, sources), str(drv), "-o", str(exe), "-lm"], check=True)
    return exe


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=4000)
    args = ap.parse_args()
    print(f"one control-application cycle, lockstep T = {PERIOD * 1e3:.0f} ms, no bus, {args.ticks} ticks "
          f"(medians without the first {WARMUP}), load average {os.getloadavg()[0]:.2f}")
    if not c_available():
        print("  C: gfw_app.c / gfw_mapping.c not in this tree yet: no C figure")
        c = None
    else:
        with tempfile.TemporaryDirectory() as tmp:
            exe = build_driver(Path(tmp), ParamStore.boot(None, str(PARM)))
            out = subprocess.run([str(exe), str(args.ticks)], check=True, capture_output=True, text=True).stdout
        task_c, cycle_c, *last_c = out.split()
        c = (float(task_c), float(cycle_c), last_c)
    task_py, cycle_py, last_py = python_run(args.ticks, "python")
    med_task = statistics.median(task_py[WARMUP:]) / 1e3
    med_cycle = statistics.median(cycle_py[WARMUP:]) / 1e3
    if c is None:
        print(f"  control task   Python {med_task:7.1f} us")
        print(f"  whole cycle    Python {med_cycle:7.1f} us")
        return 0
    _, cycle_core, last_core = python_run(args.ticks, "c")
    med_core = statistics.median(cycle_core[WARMUP:]) / 1e3
    print(f"  control task   C {c[0]:7.3f} us   Python {med_task:7.1f} us   Python / C {med_task / c[0]:6.0f}")
    print(f"  whole cycle    C {c[1]:7.3f} us   Python {med_cycle:7.1f} us   Python / C {med_cycle / c[1]:6.0f}   "
          f"(the C cycle through ctypes on the Python super-loop, --core c: {med_core:.1f} us)")
    rows = {"C": c[2], "Python": [last_py.get(codec.ID_RPDO1, b"").hex(), last_py.get(codec.ID_RPDO2, b"").hex()],
            "--core c": [last_core.get(codec.ID_RPDO1, b"").hex(), last_core.get(codec.ID_RPDO2, b"").hex()]}
    same = "the same" if rows["C"] == rows["Python"] == rows["--core c"] else "DIFFERENT"
    print("  last RPDO1 / RPDO2: " + ", ".join(f"{k} {' '.join(v)}" for k, v in rows.items()) + f" ({same})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
