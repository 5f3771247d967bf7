/*
 * golden_runner.c - replays one golden-vector header on one kernel, bit for bit.
 *
 * Built for the host (host_platform.c) and bare metal (startup.c, semihosting)
 * with  -DGV_HEADER='"pid_<form>_<arith>.h"'  and the kernel file of that
 * arithmetic (governor_pid.c, governor_pid_f32.c or governor_pid_q.c).
 * Prints one line per mismatch (case, op, what, expected and actual bits),
 * then "PASS <form>/<arith> <ops> ops" or "FAIL ..."; exits 0 / 1.
 *
 * -DGV_BENCH_STEPS=N: no check; init with the first case and call step N
 * times on its inputs (benchmarks/bench_mcu.py counts the instructions).
 */
#include <stdint.h>

#include GV_HEADER
#include "platform.h"

#if defined(GV_ARITH_DOUBLE)
#define GV_SFX
typedef double gv_real_t;
static gv_real_t gv_val(gv_sig_t b) { union { uint64_t u; double d; } x; x.u = b; return x.d; }
static gv_sig_t gv_bits(gv_real_t v) { union { uint64_t u; double d; } x; x.d = v; return x.u; }
#elif defined(GV_ARITH_FLOAT32)
#define GV_SFX _f
typedef float gv_real_t;
static gv_real_t gv_val(gv_sig_t b) { union { uint32_t u; float f; } x; x.u = b; return x.f; }
static gv_sig_t gv_bits(gv_real_t v) { union { uint32_t u; float f; } x; x.f = v; return x.u; }
#else
#define GV_SFX _q
typedef int32_t gv_real_t;
static gv_real_t gv_val(gv_sig_t b) { return (int32_t)b; }
static gv_sig_t gv_bits(gv_real_t v) { return (uint32_t)v; }
#endif

#if defined(GV_FORM_POSITIONAL)
#define GV_PRE gpid_pos
#elif defined(GV_FORM_INCREMENTAL)
#define GV_PRE gpid_inc
#else
#define GV_PRE gpid_pse
#endif

#define GV_CAT(a, b, c) a##b##c
#define GV_XCAT(a, b, c) GV_CAT(a, b, c)
#define GV_FN(name) GV_XCAT(GV_PRE, GV_SFX, name)
typedef GV_FN(_t) gv_kernel_t;

/* ---------------------------------------------------------------- adapters */

static int32_t k_init(gv_kernel_t *k, const gv_params_t *p)
{
#if defined(GV_ARITH_FIXED)
    return GV_FN(_init)(k, p);
#elif defined(GV_FORM_PSEUDO)
    return GV_FN(_init)(k, gv_val(p->kp), gv_val(p->ti), gv_val(p->td), gv_val(p->period),
                        gv_val(p->out_min), gv_val(p->out_max), gv_val(p->rate_max),
                        gv_val(p->follow_band));
#else
    return GV_FN(_init)(k, gv_val(p->kp), gv_val(p->ti), gv_val(p->td), gv_val(p->period),
                        gv_val(p->out_min), gv_val(p->out_max), gv_val(p->rate_max));
#endif
}

#if !defined(GV_BENCH_STEPS)
static int32_t k_set_gains(gv_kernel_t *k, const gv_gains_t *g)
{
#if defined(GV_ARITH_FIXED)
    return GV_FN(_set_gains)(k, g);
#else
    return GV_FN(_set_gains)(k, gv_val(g->kp), gv_val(g->ti), gv_val(g->td));
#endif
}

#endif

static gv_real_t k_step(gv_kernel_t *k, const gv_op_t *op)
{
#if defined(GV_FORM_PSEUDO)
    return GV_FN(_step)(k, gv_val(op->arg[0]), gv_val(op->arg[1]));
#else
    return GV_FN(_step)(k, gv_val(op->arg[0]));
#endif
}

#if !defined(GV_BENCH_STEPS)
/* observable state: [output/accumulator/command, integral, fault] */
static void k_state(const gv_kernel_t *k, gv_sig_t st[2], uint8_t *fault)
{
#if defined(GV_FORM_POSITIONAL)
    st[0] = gv_bits(k->output);
    st[1] = gv_bits(k->integral);
    *fault = k->core.fault ? 1u : 0u;
#elif defined(GV_FORM_INCREMENTAL)
    st[0] = gv_bits(k->accumulator);
    st[1] = 0u;
    *fault = k->core.fault ? 1u : 0u;
#else
    st[0] = gv_bits(k->y0.output);
    st[1] = gv_bits(k->y0.integral);
    *fault = k->y0.core.fault ? 1u : 0u;
#endif
}

/* ---------------------------------------------------------------- text */

static char *put_str(char *p, const char *s)
{
    while (*s != '\0') {
        *p++ = *s++;
    }
    *p = '\0';
    return p;
}

static char *put_dec(char *p, uint32_t v)
{
    char tmp[12];
    int n = 0;
    do {
        tmp[n++] = (char)('0' + (v % 10u));
        v /= 10u;
    } while (v != 0u);
    while (n > 0) {
        *p++ = tmp[--n];
    }
    *p = '\0';
    return p;
}

static char *put_hex(char *p, gv_sig_t v)
{
    static const char digits[] = "0123456789abcdef";
    int shift = (int)(sizeof(gv_sig_t) * 8u) - 4;
    p = put_str(p, "0x");
    for (; shift >= 0; shift -= 4) {
        *p++ = digits[(v >> shift) & 0xFu];
    }
    *p = '\0';
    return p;
}

static uint32_t n_fail;

static void report(const gv_case_t *c, uint32_t i, const char *what, gv_sig_t want, gv_sig_t have)
{
    char line[160];
    char *p = line;
    n_fail++;
    if (n_fail > 20u) {
        return;
    }
    p = put_str(p, "MISMATCH ");
    p = put_str(p, GV_NAME);
    p = put_str(p, " case ");
    p = put_str(p, c->name);
    p = put_str(p, " op ");
    p = put_dec(p, i);
    p = put_str(p, " ");
    p = put_str(p, what);
    p = put_str(p, ": expected ");
    p = put_hex(p, want);
    p = put_str(p, " got ");
    p = put_hex(p, have);
    (void)put_str(p, "\n");
    gv_puts(line);
}

#endif /* !GV_BENCH_STEPS */

static gv_kernel_t kernel;

#if defined(GV_BENCH_STEPS)
/* Instruction counting: init from the first case, then GV_BENCH_STEPS steps
 * cycling through that case's step inputs. */
static volatile gv_sig_t sink;

int main(void)
{
    const gv_case_t *c = &gv_cases[0];
    uint32_t n = 0u;
    uint32_t i = 0u;
    if (k_init(&kernel, &c->params) != GPID_OK) {
        gv_puts("FAIL bench init\n");
        gv_exit(1);
    }
    while (n < (uint32_t)(GV_BENCH_STEPS)) {
        const gv_op_t *op = &gv_ops[c->first + i];
        if (op->op == GV_STEP) {
            sink = gv_bits(k_step(&kernel, op));
            n++;
        }
        i++;
        if (i == c->n_ops) {
            i = 0u;
        }
    }
    gv_puts("BENCH done\n");
    gv_exit(0);
    return 0;
}
#else
int main(void)
{
    uint32_t ci;
    uint32_t n_ops = 0u;
    char line[96];
    char *p;

    for (ci = 0u; ci < GV_N_CASES; ci++) {
        const gv_case_t *c = &gv_cases[ci];
        uint32_t i;
        if (k_init(&kernel, &c->params) != GPID_OK) {
            report(c, 0u, "init refused", 0u, 1u);
            continue;
        }
        for (i = 0u; i < c->n_ops; i++) {
            const gv_op_t *op = &gv_ops[c->first + i];
            gv_sig_t st[2];
            uint8_t fault;
            if (op->op == GV_STEP) {
                gv_sig_t r = gv_bits(k_step(&kernel, op));
                if (r != op->result) {
                    report(c, i, "result", op->result, r);
                }
            } else if (op->op == GV_SET_GAINS) {
                if (k_set_gains(&kernel, &gv_gains[op->gains]) != GPID_OK) {
                    report(c, i, "set_gains refused", 0u, 1u);
                }
            } else if (op->op == GV_TRACK) {
                GV_FN(_track)(&kernel, gv_val(op->arg[0]));
            } else {
                GV_FN(_reset)(&kernel);
            }
            k_state(&kernel, st, &fault);
            if (st[0] != op->state[0]) {
                report(c, i, "state[0]", op->state[0], st[0]);
            }
            if (st[1] != op->state[1]) {
                report(c, i, "integral", op->state[1], st[1]);
            }
            if (fault != op->fault) {
                report(c, i, "fault", op->fault, fault);
            }
            n_ops++;
        }
    }
    p = put_str(line, (n_fail == 0u) ? "PASS " : "FAIL ");
    p = put_str(p, GV_NAME);
    p = put_str(p, " ");
    p = put_dec(p, n_ops);
    p = put_str(p, " ops, ");
    p = put_dec(p, n_fail);
    (void)put_str(p, " mismatches\n");
    gv_puts(line);
    gv_exit((n_fail == 0u && n_ops == GV_N_OPS) ? 0 : 1);
    return 0;
}
#endif
