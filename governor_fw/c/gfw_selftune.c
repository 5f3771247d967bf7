/* gfw_selftune.c -- mirrors governor_fw/control/selftune.py: the self-tuning governor (see
 * gfw_selftune.h). The same operations in the same order as SelfTuner.tick and _model, so every
 * estimate, block sum, filter state and target gain is bit-identical with the Python. */
#include "gfw_selftune.h"

#include "gfw_tuning.h"

#include <stddef.h>

#define P0          GFW_R(1.0e4)   /* _P0: RLS P(0) = p0 I (a weak prior) */
#define N_PARAMS    3       /* _N: parameters of each regression */
#define EXC_MEMORY  GFW_R(0.9)     /* _EXC_MEMORY: excitation measure, EW mean over about 10 samples */
#define HP          GFW_R(0.02)    /* _HP: high-pass of the regressions, EW mean over about 50 samples */

static const char *const field_names[GFW_STUNE_F_COUNT] = {
    "", "enabled", "decimation", "min_updates", "period", "excitation_min", "covariance_max",
    "servo_time", "kp_min", "ki_min", "step_max", "zeta", "kp_max", "ki_max", "forgetting",
    "prbs_clock", "prbs_amplitude",
};

const char *gfw_selftune_field_name(gfw_selftune_field_t field)
{
    const char *name = "";
    if ((field > GFW_STUNE_F_NONE) && (field < GFW_STUNE_F_COUNT)) {
        name = field_names[field];
    }
    return name;
}

static bool finite(gfw_real_t x)
{
    return (x - x) == GFW_R(0.0);
}

static bool positive(gfw_real_t x)
{
    return finite(x) && (x > GFW_R(0.0));
}

/* no excitation measure, no model, no targets (the constructor's values, and reset's) */
static void forget_model(gfw_selftune_t *st)
{
    st->excitation = GFW_R(0.0);
    st->covariance = GFW_R(0.0);
    st->gain = GFW_R(0.0);
    st->head_gain = GFW_R(0.0);
    st->column_time = GFW_R(0.0);
    st->zero_time = GFW_R(0.0);
    st->kp_target = GFW_R(0.0);
    st->ki_target = GFW_R(0.0);
}

void gfw_selftune_construct(gfw_selftune_t *st)
{
    if (st != NULL) {
        gfw_rls_construct(&st->turbine);
        gfw_rls_construct(&st->column);
        gfw_prbs_construct(&st->prbs);
        st->enabled = false;
        st->decimation = 5U;
        st->period = GFW_R(0.02);
        st->excitation_min = GFW_R(1e-6);
        st->covariance_max = GFW_R(0.01);
        st->min_updates = 20U;
        st->zeta = GFW_R(0.8);
        st->servo_time = GFW_R(0.55);
        st->kp_min = GFW_R(0.2);
        st->kp_max = GFW_R(20.0);
        st->ki_min = GFW_R(0.2);
        st->ki_max = GFW_R(40.0);
        st->step_max = GFW_R(0.05);
        st->prbs_amplitude = GFW_R(0.0);
        st->state = GFW_STUNE_OFF;
        st->n = 0U;
        st->sum_y = GFW_R(0.0);
        st->sum_h = GFW_R(0.0);
        st->sum_p = GFW_R(0.0);
        st->have_prev = false;
        st->y1 = GFW_R(0.0);
        st->h1 = GFW_R(0.0);
        st->y_slow = GFW_R(0.0);
        st->h_slow = GFW_R(0.0);
        st->p_slow = GFW_R(0.0);
        st->yf1 = GFW_R(0.0);
        st->hf1 = GFW_R(0.0);
        forget_model(st);
        st->retunes = 0U;
        st->pc_offset = GFW_R(0.0);
        /* initial estimates (weak): the ideal turbine at rated head, a column of tau = 2 T_s */
        st->theta_turbine[0] = GFW_R(1.0);
        st->theta_turbine[1] = GFW_R(1.5);
        st->theta_turbine[2] = GFW_R(0.0);
        st->theta_column[0] = GFW_R(0.6);
        st->theta_column[1] = -GFW_R(0.5);
        st->theta_column[2] = GFW_R(0.0);
    }
}

/* _check_prbs: clock first, then the amplitude */
static gfw_selftune_field_t check_prbs(gfw_real_t amplitude, int32_t clock)
{
    gfw_selftune_field_t f = GFW_STUNE_F_NONE;
    if (clock < 1) {
        f = GFW_STUNE_F_PRBS_CLOCK;
    } else if (!(finite(amplitude) && (GFW_R(0.0) <= amplitude) && (amplitude <= GFW_R(0.1)))) {
        f = GFW_STUNE_F_PRBS_AMPLITUDE;
    } else {
        /* accepted */
    }
    return f;
}

/* the checks of SelfTuner.configure, in its order */
static gfw_selftune_field_t check(const gfw_selftune_params_t *p)
{
    gfw_selftune_field_t f = GFW_STUNE_F_NONE;
    /* enabled: a bool by type */
    if (p->decimation < 1) {
        f = GFW_STUNE_F_DECIMATION;
    } else if (p->min_updates < 1) {
        f = GFW_STUNE_F_MIN_UPDATES;
    } else if (!positive(p->period)) {
        f = GFW_STUNE_F_PERIOD;
    } else if (!positive(p->excitation_min)) {
        f = GFW_STUNE_F_EXCITATION_MIN;
    } else if (!positive(p->covariance_max)) {
        f = GFW_STUNE_F_COVARIANCE_MAX;
    } else if (!positive(p->servo_time)) {
        f = GFW_STUNE_F_SERVO_TIME;
    } else if (!positive(p->kp_min)) {
        f = GFW_STUNE_F_KP_MIN;
    } else if (!positive(p->ki_min)) {
        f = GFW_STUNE_F_KI_MIN;
    } else if (!positive(p->step_max)) {
        f = GFW_STUNE_F_STEP_MAX;
    } else if (!(finite(p->zeta) && (GFW_R(0.0) < p->zeta) && (p->zeta <= GFW_R(1.0)))) {
        f = GFW_STUNE_F_ZETA;
    } else if (!(finite(p->kp_max) && (p->kp_max >= p->kp_min))) {
        f = GFW_STUNE_F_KP_MAX;
    } else if (!(finite(p->ki_max) && (p->ki_max >= p->ki_min))) {
        f = GFW_STUNE_F_KI_MAX;
    } else if (gfw_rls_check(N_PARAMS, p->forgetting, P0, (gfw_real_t)N_PARAMS * P0, NULL) != GFW_OK) {
        f = GFW_STUNE_F_FORGETTING;  /* the only argument of rls_check that can be refused here */
    } else {
        f = check_prbs(p->prbs_amplitude, p->prbs_clock);
    }
    return f;
}

/* configure_prbs after its checks */
static void set_prbs(gfw_selftune_t *st, gfw_real_t amplitude, int32_t clock)
{
    (void)gfw_prbs_init(&st->prbs, GFW_STUNE_PRBS_REGISTER, clock, amplitude, 1, NULL);
    st->prbs_amplitude = amplitude;
    st->pc_offset = GFW_R(0.0);
}

gfw_status_t gfw_selftune_configure(gfw_selftune_t *st, const gfw_selftune_params_t *p,
                                    gfw_selftune_field_t *bad)
{
    gfw_status_t rc = GFW_E_NULL;
    gfw_selftune_field_t f = GFW_STUNE_F_NONE;
    if ((st != NULL) && (p != NULL)) {
        f = check(p);
        if (f == GFW_STUNE_F_NONE) {
            (void)gfw_rls_init(&st->turbine, N_PARAMS, p->forgetting, P0, (gfw_real_t)N_PARAMS * P0,
                               st->theta_turbine, NULL);
            (void)gfw_rls_init(&st->column, N_PARAMS, p->forgetting, P0, (gfw_real_t)N_PARAMS * P0,
                               st->theta_column, NULL);
            set_prbs(st, p->prbs_amplitude, p->prbs_clock);
            st->enabled = p->enabled;
            st->period = p->period;
            st->decimation = (uint32_t)p->decimation;
            st->excitation_min = p->excitation_min;
            st->covariance_max = p->covariance_max;
            st->min_updates = (uint32_t)p->min_updates;
            st->zeta = p->zeta;
            st->servo_time = p->servo_time;
            st->kp_min = p->kp_min;
            st->kp_max = p->kp_max;
            st->ki_min = p->ki_min;
            st->ki_max = p->ki_max;
            st->step_max = p->step_max;
            gfw_selftune_reset(st);
            rc = GFW_OK;
        } else {
            rc = (f == GFW_STUNE_F_FORGETTING) ? gfw_rls_check(N_PARAMS, p->forgetting, P0,
                                                                (gfw_real_t)N_PARAMS * P0, NULL)
                                               : GFW_E_RANGE;
        }
    }
    if (bad != NULL) {
        *bad = f;
    }
    return rc;
}

gfw_status_t gfw_selftune_configure_prbs(gfw_selftune_t *st, gfw_real_t amplitude, int32_t clock,
                                         gfw_selftune_field_t *bad)
{
    gfw_status_t rc = GFW_E_NULL;
    gfw_selftune_field_t f = GFW_STUNE_F_NONE;
    if (st != NULL) {
        f = check_prbs(amplitude, clock);
        if (f == GFW_STUNE_F_NONE) {
            set_prbs(st, amplitude, clock);
            rc = GFW_OK;
        } else {
            rc = GFW_E_RANGE;
        }
    }
    if (bad != NULL) {
        *bad = f;
    }
    return rc;
}

void gfw_selftune_reset(gfw_selftune_t *st)
{
    if (st != NULL) {
        gfw_rls_reset(&st->turbine, st->theta_turbine);
        gfw_rls_reset(&st->column, st->theta_column);
        gfw_prbs_reset(&st->prbs);
        forget_model(st);
        gfw_selftune_idle(st);
        if (st->enabled) {
            st->state = GFW_STUNE_IDLE;
        } else {
            st->state = GFW_STUNE_OFF;
        }
    }
}

void gfw_selftune_idle(gfw_selftune_t *st)
{
    if (st != NULL) {
        st->n = 0U;
        st->sum_y = GFW_R(0.0);
        st->sum_h = GFW_R(0.0);
        st->sum_p = GFW_R(0.0);
        st->have_prev = false;
        st->pc_offset = GFW_R(0.0);
        if (st->enabled) {
            st->state = GFW_STUNE_IDLE;
        }
    }
}

static gfw_real_t clamp(gfw_real_t v, gfw_real_t lo, gfw_real_t hi)
{
    gfw_real_t out = v;
    if (v < lo) {
        out = lo;
    } else if (v > hi) {
        out = hi;
    } else {
        /* inside */
    }
    return out;
}

/* _model: the continuous model and the rule's gains from the estimates; true when confident
 * and plausible */
static bool model(gfw_selftune_t *st, gfw_real_t power_droop)
{
    const gfw_rls_t *tu = &st->turbine;
    const gfw_rls_t *co = &st->column;
    gfw_real_t cov_t = tu->sigma2 * gfw_rls_trace(tu);
    gfw_real_t cov_c = co->sigma2 * gfw_rls_trace(co);
    bool ok = false;
    st->covariance = (cov_t > cov_c) ? cov_t : cov_c;
    if ((tu->updates >= st->min_updates) && (st->covariance <= st->covariance_max)) {
        gfw_real_t pole = co->theta[0];
        if ((GFW_R(0.0) < pole) && (pole < GFW_R(1.0))) {
            gfw_real_t ts = st->period * (gfw_real_t)st->decimation;
            gfw_real_t tau = GFW_R(0.5) * ts * (GFW_R(1.0) + pole) / (GFW_R(1.0) - pole);   /* Tustin inverse */
            gfw_real_t beta = co->theta[1] * ts / (GFW_R(1.0) - pole);        /* -e_qy T_w */
            gfw_real_t e_y = tu->theta[0];
            gfw_real_t e_h = tu->theta[1];
            if ((beta < GFW_R(0.0)) && (GFW_STUNE_GAIN_LO <= e_y) && (e_y <= GFW_STUNE_GAIN_HI)
                && (GFW_STUNE_COLUMN_TIME_LO <= tau) && (tau <= GFW_STUNE_COLUMN_TIME_HI)) {
                gfw_real_t tz = -tau - (e_h * beta / e_y);
                if ((GFW_STUNE_ZERO_TIME_LO <= tz) && (tz <= GFW_STUNE_ZERO_TIME_HI)) {
                    gfw_real_t droop_gain = power_droop * e_y;  /* e_p K */
                    st->gain = e_y;
                    st->head_gain = e_h;
                    st->column_time = tau;
                    st->zero_time = tz;
                    if (droop_gain > GFW_R(0.0)) {
                        gfw_real_t k = gfw_tuning_power_loop_gain(tz, st->servo_time, st->zeta);
                        gfw_real_t ki = k / droop_gain;
                        gfw_real_t kp = ki * tau;
                        st->kp_target = clamp(kp, st->kp_min, st->kp_max);
                        st->ki_target = clamp(ki, st->ki_min, st->ki_max);
                        st->retunes += 1U;  /* wraps */
                        ok = true;
                    }
                }
            }
        }
    }
    return ok;
}

/* one RLS sample (y, h, p: this block's averages); the part of tick after the first sample */
static bool sample(gfw_selftune_t *st, gfw_real_t y, gfw_real_t h, gfw_real_t p, gfw_real_t power_droop)
{
    gfw_real_t dy = y - st->y1;
    gfw_real_t yf;
    gfw_real_t hf;
    gfw_real_t pf;
    bool ok = false;
    /* both regressions on high-passed signals: zero-mean regressors, a drifting operating
     * point becomes a constant the offsets c1, c2 take */
    st->y_slow += HP * (y - st->y_slow);
    st->h_slow += HP * (h - st->h_slow);
    st->p_slow += HP * (p - st->p_slow);
    yf = y - st->y_slow;
    hf = h - st->h_slow;
    pf = p - st->p_slow;
    st->excitation = (EXC_MEMORY * st->excitation) + ((GFW_R(1.0) - EXC_MEMORY) * dy * dy);
    if (st->excitation >= st->excitation_min) {
        int32_t stepped;
        st->turbine.phi[0] = yf;
        st->turbine.phi[1] = hf;
        st->turbine.phi[2] = GFW_R(1.0);
        st->column.phi[0] = st->hf1;
        st->column.phi[1] = yf - st->yf1;
        st->column.phi[2] = GFW_R(1.0);
        stepped = gfw_rls_step(&st->turbine, pf);          /* both steps, turbine first */
        stepped += gfw_rls_step(&st->column, hf);
        if (stepped == 2) {
            ok = model(st, power_droop);
        }
    }
    st->y1 = y;
    st->h1 = h;
    st->yf1 = yf;
    st->hf1 = hf;
    if (ok) {
        st->state = GFW_STUNE_CONFIDENT;
    } else {
        st->state = GFW_STUNE_ESTIMATING;
    }
    return ok;
}

bool gfw_selftune_tick(gfw_selftune_t *st, gfw_real_t gate, gfw_real_t head, gfw_real_t power,
                       gfw_real_t power_droop)
{
    bool ok = false;
    if (st != NULL) {
        if (st->prbs_amplitude > GFW_R(0.0)) {
            st->pc_offset = gfw_prbs_step(&st->prbs);
        }
        st->sum_y += gate;
        st->sum_h += head;
        st->sum_p += power;
        st->n += 1U;
        if (st->n >= st->decimation) {
            gfw_real_t inv = GFW_R(1.0) / (gfw_real_t)st->n;
            gfw_real_t y = st->sum_y * inv;
            gfw_real_t h = st->sum_h * inv;
            gfw_real_t p = st->sum_p * inv;
            st->n = 0U;
            st->sum_y = GFW_R(0.0);
            st->sum_h = GFW_R(0.0);
            st->sum_p = GFW_R(0.0);
            if (!st->have_prev) {
                st->have_prev = true;
                st->y1 = y;
                st->h1 = h;
                st->y_slow = y;
                st->h_slow = h;
                st->p_slow = p;
                st->yf1 = GFW_R(0.0);
                st->hf1 = GFW_R(0.0);
                st->state = GFW_STUNE_ESTIMATING;
            } else {
                ok = sample(st, y, h, p, power_droop);
            }
        }
    }
    return ok;
}
