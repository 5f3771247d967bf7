/* gfw_analog.c -- mirrors governor_fw/control/analog.py: analog_to_pid, pid_to_analog and the
 * analog-equivalent structure AnalogPID (see gfw_analog.h). The same operations in the same
 * order as the Python, so every stroke and state value is bit-identical. */
#include "gfw_analog.h"

#include <math.h>
#include <stddef.h>

#define INF ((gfw_real_t)INFINITY)

static const char *const field_names[GFW_ANALOG_F_COUNT] = {
    "", "period", "out_min/out_max", "rate_max", "permanent_droop", "temporary_droop",
    "dashpot_time", "derivative_time", "servo_time", "kp", "ti", "td",
};

const char *gfw_analog_field_name(gfw_analog_field_t field)
{
    const char *name = "";
    if ((field > GFW_ANALOG_F_NONE) && (field < GFW_ANALOG_F_COUNT)) {
        name = field_names[field];
    }
    return name;
}

static bool finite(gfw_real_t v)
{
    return isfinite(v) != 0;
}

/* ---- parameter conversions ----------------------------------------------------------------- */

gfw_status_t gfw_analog_to_pid(gfw_real_t temporary_droop, gfw_real_t dashpot_time,
                               gfw_real_t derivative_time, gfw_real_t *kp, gfw_real_t *ti, gfw_real_t *t_d,
                               gfw_analog_field_t *bad)
{
    gfw_status_t st = GFW_E_RANGE;
    gfw_analog_field_t f = GFW_ANALOG_F_NONE;
    gfw_real_t bt = temporary_droop;
    gfw_real_t td = dashpot_time;
    gfw_real_t tn = derivative_time;
    if ((kp == NULL) || (ti == NULL) || (t_d == NULL)) {
        st = GFW_E_NULL;
    } else if (!finite(bt)) {
        f = GFW_ANALOG_F_TEMPORARY_DROOP;
        st = GFW_E_NOT_FINITE;
    } else if (!finite(td)) {
        f = GFW_ANALOG_F_DASHPOT_TIME;
        st = GFW_E_NOT_FINITE;
    } else if (!finite(tn)) {
        f = GFW_ANALOG_F_DERIVATIVE_TIME;
        st = GFW_E_NOT_FINITE;
    } else if (bt <= GFW_R(0.0)) {
        f = GFW_ANALOG_F_TEMPORARY_DROOP;
    } else if (td <= GFW_R(0.0)) {
        f = GFW_ANALOG_F_DASHPOT_TIME;
    } else if (tn < GFW_R(0.0)) {
        f = GFW_ANALOG_F_DERIVATIVE_TIME;
    } else {
        gfw_real_t den = bt * td;
        gfw_real_t k = (den > GFW_R(0.0)) ? ((td + tn) / den) : INF;  /* b_t T_d may underflow to 0 */
        gfw_real_t i = td + tn;
        gfw_real_t d = (tn * td) / (td + tn);
        if (!(k < INF)) {   /* T_I overflowing makes Kp overflow too */
            f = GFW_ANALOG_F_TEMPORARY_DROOP;
        } else if (!(d < INF)) {
            f = GFW_ANALOG_F_DERIVATIVE_TIME;
        } else {
            *kp = k;
            *ti = i;
            *t_d = d;
            st = GFW_OK;
        }
    }
    if (bad != NULL) {
        *bad = f;
    }
    return st;
}

/* T_d (the larger root), T_n for finite Kp > 0, T_I >= 4 T_D > 0 (as pid_to_analog and
 * AnalogPID.set_gains compute them); den = Kp T_d */
static void roots(gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t *dashpot, gfw_real_t *deriv, gfw_real_t *den)
{
    gfw_real_t root = GFW_SQRT((ti * ti) - ((GFW_R(4.0) * ti) * td));
    gfw_real_t dp = GFW_R(0.5) * (ti + root);
    gfw_real_t dv = (td > GFW_R(0.0)) ? (ti - dp) : GFW_R(0.0);
    if (dv < GFW_R(0.0)) {
        dv = GFW_R(0.0);
    }
    *dashpot = dp;
    *deriv = dv;
    *den = kp * dp;
}

gfw_status_t gfw_pid_to_analog(gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t *temporary_droop,
                               gfw_real_t *dashpot_time, gfw_real_t *derivative_time,
                               gfw_analog_field_t *bad)
{
    gfw_status_t st = GFW_E_RANGE;
    gfw_analog_field_t f = GFW_ANALOG_F_NONE;
    if ((temporary_droop == NULL) || (dashpot_time == NULL) || (derivative_time == NULL)) {
        st = GFW_E_NULL;
    } else if (!finite(kp)) {
        f = GFW_ANALOG_F_KP;
        st = GFW_E_NOT_FINITE;
    } else if (!finite(ti)) {
        f = GFW_ANALOG_F_TI;
        st = GFW_E_NOT_FINITE;
    } else if (!finite(td)) {
        f = GFW_ANALOG_F_TD;
        st = GFW_E_NOT_FINITE;
    } else if (kp <= GFW_R(0.0)) {
        f = GFW_ANALOG_F_KP;
    } else if (ti <= GFW_R(0.0)) {
        f = GFW_ANALOG_F_TI;
    } else if (td < GFW_R(0.0)) {
        f = GFW_ANALOG_F_TD;
    } else if (((ti * ti) - ((GFW_R(4.0) * ti) * td)) < GFW_R(0.0)) {
        f = GFW_ANALOG_F_TI;   /* complex roots: no series (T_n s + 1)(T_d s + 1) */
        st = GFW_E_CONFLICT;
    } else {
        gfw_real_t dashpot;
        gfw_real_t deriv;
        gfw_real_t den;
        gfw_real_t bt;
        roots(kp, ti, td, &dashpot, &deriv, &den);
        bt = ((GFW_R(0.0) < den) && (den < INF)) ? (ti / den) : GFW_R(0.0);
        if (!(dashpot < INF)) {
            f = GFW_ANALOG_F_TI;
        } else if (!((GFW_R(0.0) < bt) && (bt < INF))) {
            f = GFW_ANALOG_F_KP;
        } else {
            *temporary_droop = bt;
            *dashpot_time = dashpot;
            *derivative_time = deriv;
            st = GFW_OK;
        }
    }
    if (bad != NULL) {
        *bad = f;
    }
    return st;
}

/* ---- the structure ------------------------------------------------------------------------- */

typedef struct {
    gfw_real_t h;
    gfw_real_t g;
    gfw_real_t c;
    gfw_real_t a11;
    gfw_real_t a12;
    gfw_real_t a21;
    gfw_real_t a22;
    gfw_real_t det;
} coef_t;

/* The coefficients of (b_p, b_t, T_d, T_AL) and T, and the parameter whose value makes one
 * overflow (NONE if none; AnalogPID._set and _overflow). */
static gfw_analog_field_t coefficients(gfw_real_t period, gfw_real_t bp, gfw_real_t bt, gfw_real_t tdash,
                                       gfw_real_t tal, coef_t *k)
{
    gfw_analog_field_t f = GFW_ANALOG_F_NONE;
    gfw_real_t delta = bp + bt;
    k->h = GFW_R(0.5) * period;
    k->g = (GFW_R(0.5) * period) / tdash;
    k->c = GFW_R(1.0) / tal;
    k->a11 = GFW_R(1.0) + ((k->h * delta) * k->c);
    k->a12 = -k->h;
    k->a21 = ((-k->g) * bt) * k->c;
    k->a22 = GFW_R(1.0) + k->g;
    k->det = (k->a11 * k->a22) - (k->a12 * k->a21);
    if (!(k->g < INF)) {
        f = GFW_ANALOG_F_DASHPOT_TIME;
    } else if (!(k->c < INF)) {
        f = GFW_ANALOG_F_SERVO_TIME;
    } else if (!(finite(k->a11) && finite(k->a21) && finite(k->det) && (k->det > GFW_R(0.0)))) {
        f = GFW_ANALOG_F_TEMPORARY_DROOP;
    } else {
        /* usable */
    }
    return f;
}

/* AnalogPID._set's checks in its order; NONE if the set is accepted (then `k` holds its
 * coefficients) */
static gfw_analog_field_t check_set(gfw_real_t period, gfw_real_t bp, gfw_real_t bt, gfw_real_t tdash, gfw_real_t tn,
                                    gfw_real_t tal, coef_t *k, gfw_status_t *st)
{
    gfw_analog_field_t f = GFW_ANALOG_F_NONE;
    *st = GFW_E_NOT_FINITE;
    if (!finite(bp)) {
        f = GFW_ANALOG_F_PERMANENT_DROOP;
    } else if (!finite(bt)) {
        f = GFW_ANALOG_F_TEMPORARY_DROOP;
    } else if (!finite(tdash)) {
        f = GFW_ANALOG_F_DASHPOT_TIME;
    } else if (!finite(tn)) {
        f = GFW_ANALOG_F_DERIVATIVE_TIME;
    } else if (!finite(tal)) {
        f = GFW_ANALOG_F_SERVO_TIME;
    } else {
        *st = GFW_E_RANGE;
        if (bp < GFW_R(0.0)) {
            f = GFW_ANALOG_F_PERMANENT_DROOP;
        } else if (bt <= GFW_R(0.0)) {
            f = GFW_ANALOG_F_TEMPORARY_DROOP;
        } else if (tdash <= GFW_R(0.0)) {
            f = GFW_ANALOG_F_DASHPOT_TIME;
        } else if (tn < GFW_R(0.0)) {
            f = GFW_ANALOG_F_DERIVATIVE_TIME;
        } else if (tal <= GFW_R(0.0)) {
            f = GFW_ANALOG_F_SERVO_TIME;
        } else {
            f = coefficients(period, bp, bt, tdash, tal, k);
        }
    }
    if (f == GFW_ANALOG_F_NONE) {
        *st = GFW_OK;
    }
    return f;
}

static void store(gfw_analog_t *s, gfw_real_t bp, gfw_real_t bt, gfw_real_t tdash, gfw_real_t tn, gfw_real_t tal,
                  const coef_t *k)
{
    s->permanent_droop = bp;
    s->temporary_droop = bt;
    s->dashpot_time = tdash;
    s->derivative_time = tn;
    s->servo_time = tal;
    s->h = k->h;
    s->g = k->g;
    s->c = k->c;
    s->a11 = k->a11;
    s->a12 = k->a12;
    s->a21 = k->a21;
    s->a22 = k->a22;
    s->det = k->det;
}

static gfw_real_t rate_term(const gfw_analog_t *s, gfw_real_t e, gfw_real_t y, gfw_real_t q)
{
    return ((e - ((s->permanent_droop + s->temporary_droop) * y))
            + (s->permanent_droop * s->stroke_setpoint)) + q;
}

gfw_status_t gfw_analog_init(gfw_analog_cfg_t *cfg, gfw_analog_t *s,
                             const gfw_analog_params_t *p, gfw_analog_field_t *bad)
{
    gfw_status_t st = GFW_E_RANGE;
    gfw_analog_field_t f = GFW_ANALOG_F_NONE;
    coef_t k = {GFW_R(0.0), GFW_R(0.0), GFW_R(0.0), GFW_R(0.0), GFW_R(0.0), GFW_R(0.0), GFW_R(0.0), GFW_R(0.0)};
    if ((cfg == NULL) || (s == NULL) || (p == NULL)) {
        st = GFW_E_NULL;
    } else if (!finite(p->period)) {
        f = GFW_ANALOG_F_PERIOD;
        st = GFW_E_NOT_FINITE;
    } else if (p->period <= GFW_R(0.0)) {
        f = GFW_ANALOG_F_PERIOD;
    } else if ((p->out_min != p->out_min) || (p->out_max != p->out_max)
               || (p->out_min > p->out_max)) {
        f = GFW_ANALOG_F_OUT_LIMITS;
    } else if ((p->rate_max != p->rate_max) || (p->rate_max <= GFW_R(0.0))) {
        f = GFW_ANALOG_F_RATE_MAX;
    } else {
        f = check_set(p->period, p->permanent_droop, p->temporary_droop, p->dashpot_time,
                      p->derivative_time, p->servo_time, &k, &st);
        if (f == GFW_ANALOG_F_NONE) {
            cfg->period = p->period;
            cfg->out_min = p->out_min;
            cfg->out_max = p->out_max;
            cfg->rate_max = p->rate_max;
            cfg->dy_max = p->rate_max * p->period;
            s->stroke_setpoint = GFW_R(0.0);
            store(s, p->permanent_droop, p->temporary_droop, p->dashpot_time,
                  p->derivative_time, p->servo_time, &k);
            gfw_analog_reset(cfg, s);
        }
    }
    if (bad != NULL) {
        *bad = f;
    }
    return st;
}

void gfw_analog_reset(const gfw_analog_cfg_t *cfg, gfw_analog_t *s)
{
    if ((cfg != NULL) && (s != NULL)) {
        gfw_real_t y = ((cfg->out_min <= GFW_R(0.0)) && (GFW_R(0.0) <= cfg->out_max)) ? GFW_R(0.0) : cfg->out_min;
        s->fault = false;
        s->fresh = false;
        s->e = GFW_R(0.0);
        s->y = y;
        s->q = s->temporary_droop * y;
        s->w = s->servo_time * y;
        s->f = rate_term(s, GFW_R(0.0), y, s->q);
    }
}

gfw_status_t gfw_analog_set_analog(const gfw_analog_cfg_t *cfg, gfw_analog_t *s,
                                   gfw_real_t temporary_droop, gfw_real_t dashpot_time,
                                   gfw_real_t derivative_time, gfw_real_t permanent_droop,
                                   gfw_real_t servo_time, gfw_analog_field_t *bad)
{
    gfw_status_t st = GFW_E_NULL;
    gfw_analog_field_t f = GFW_ANALOG_F_NONE;
    if ((cfg != NULL) && (s != NULL)) {
        coef_t k = {GFW_R(0.0), GFW_R(0.0), GFW_R(0.0), GFW_R(0.0), GFW_R(0.0), GFW_R(0.0), GFW_R(0.0), GFW_R(0.0)};
        f = check_set(cfg->period, permanent_droop, temporary_droop, dashpot_time,
                      derivative_time, servo_time, &k, &st);
        if (f == GFW_ANALOG_F_NONE) {
            gfw_real_t y = s->y;
            gfw_real_t z = (s->temporary_droop * y) - s->q;  /* dashpot displacement, kept */
            store(s, permanent_droop, temporary_droop, dashpot_time, derivative_time,
                  servo_time, &k);
            s->q = (s->temporary_droop * y) - z;
            s->w = (s->servo_time * y) - (s->derivative_time * s->e);
            s->f = rate_term(s, s->e, y, s->q);
        }
    }
    if (bad != NULL) {
        *bad = f;
    }
    return st;
}

bool gfw_analog_set_gains(const gfw_analog_cfg_t *cfg, gfw_analog_t *s, gfw_real_t kp, gfw_real_t ti,
                          gfw_real_t td)
{
    bool ok = false;
    if ((cfg != NULL) && (s != NULL)
        && ((kp > GFW_R(0.0)) && (ti > GFW_R(0.0)) && (td >= GFW_R(0.0)))
        && (ti != INF) && (kp != INF) && (td != INF) && !(ti < (GFW_R(4.0) * td))) {
        gfw_real_t dashpot;
        gfw_real_t deriv;
        gfw_real_t den;
        roots(kp, ti, td, &dashpot, &deriv, &den);
        /* an extreme gain table: T_I^2 or 1/Kp overflow (as gfw_pid_to_analog refuses them) */
        if ((dashpot < INF) && (GFW_R(0.0) < den) && (den < INF)) {
            gfw_real_t bt = ti / den;
            coef_t k;
            if ((GFW_R(0.0) < bt) && (bt < INF)
                && (coefficients(cfg->period, s->permanent_droop, bt, dashpot, s->servo_time, &k)
                    == GFW_ANALOG_F_NONE)) {
                ok = gfw_analog_set_analog(cfg, s, bt, dashpot, deriv, s->permanent_droop,
                                           s->servo_time, NULL) == GFW_OK;
            }
        }
    }
    return ok;
}

void gfw_analog_track(const gfw_analog_cfg_t *cfg, gfw_analog_t *s, gfw_real_t y)
{
    if ((cfg != NULL) && (s != NULL)) {
        if (!finite(y)) {
            s->fault = true;
        } else {
            if (y > cfg->out_max) {
                y = cfg->out_max;
            } else if (y < cfg->out_min) {
                y = cfg->out_min;
            } else {
                /* inside the end stops */
            }
            s->y = y;
            s->q = s->temporary_droop * y;          /* dashpot at rest, z = 0 */
            s->w = (s->servo_time * y) - (s->derivative_time * s->e);
            s->f = rate_term(s, s->e, y, s->q);
            s->fresh = true;
        }
    }
}

gfw_real_t gfw_analog_step(const gfw_analog_cfg_t *cfg, gfw_analog_t *s, gfw_real_t e)
{
    gfw_real_t out = NAN;
    if ((cfg != NULL) && (s != NULL)) {
        out = s->y;
        if (!finite(e)) {
            s->fault = true;
        } else {
            gfw_real_t h;
            gfw_real_t g;
            gfw_real_t c;
            gfw_real_t tn;
            gfw_real_t bt;
            gfw_real_t bp;
            gfw_real_t y_prev;
            gfw_real_t q_prev;
            gfw_real_t r1;
            gfw_real_t r2q;
            gfw_real_t r2;
            gfw_real_t w;
            gfw_real_t q;
            gfw_real_t y;
            gfw_real_t dy;
            gfw_real_t f;
            bool lim = false;
            if (s->fault || s->fresh) {
                /* resume from the held stroke with e(k-1) = e(k), dashpot pre-charged so the
                 * servomotor starts at rest: the integral action only */
                gfw_real_t z;
                s->fault = false;
                s->fresh = false;
                y = s->y;
                z = e - (s->permanent_droop * (y - s->stroke_setpoint));
                s->q = (s->temporary_droop * y) - z;
                s->e = e;
                s->w = (s->servo_time * y) - (s->derivative_time * e);
                s->f = rate_term(s, e, y, s->q);
            }
            h = s->h;
            g = s->g;
            c = s->c;
            tn = s->derivative_time;
            bt = s->temporary_droop;
            bp = s->permanent_droop;
            y_prev = s->y;
            q_prev = s->q;
            /* trapezoid: w_k - h f_k = w_{k-1} + h f_{k-1};
             *            (1+g) q_k - g b_t y_k = q_{k-1} + g (b_t y_{k-1} - q_{k-1}) */
            r1 = (((s->w + (h * s->f)) + (h * e)) - ((((h * (bp + bt)) * c) * tn) * e))
                 + ((h * bp) * s->stroke_setpoint);
            r2q = q_prev + (g * ((bt * y_prev) - q_prev));
            r2 = r2q + ((((g * bt) * c) * tn) * e);
            w = ((r1 * s->a22) - (s->a12 * r2)) / s->det;
            q = ((s->a11 * r2) - (s->a21 * r1)) / s->det;
            y = c * (w + (tn * e));
            /* servomotor speed and end stops: the stroke stops, the integrator holds the
             * stroke (no wind-up), the dashpot follows the real stroke */
            dy = y - y_prev;
            if (dy > cfg->dy_max) {
                y = y_prev + cfg->dy_max;
                lim = true;
            } else if (dy < -cfg->dy_max) {
                y = y_prev - cfg->dy_max;
                lim = true;
            } else {
                /* within the servomotor speed */
            }
            if (y > cfg->out_max) {
                y = cfg->out_max;
                lim = true;
            } else if (y < cfg->out_min) {
                y = cfg->out_min;
                lim = true;
            } else {
                /* within the end stops */
            }
            if (lim) {
                w = (s->servo_time * y) - (tn * e);
                q = (r2q + ((g * bt) * y)) / (GFW_R(1.0) + g);
            }
            f = rate_term(s, e, y, q);
            if (!(finite(y) && finite(w) && finite(q) && finite(f))) {
                /* a finite but extreme input overflowed: hold the stroke, never NaN or inf */
                s->fault = true;
            } else {
                s->w = w;
                s->q = q;
                s->y = y;
                s->e = e;
                s->f = f;
                out = y;
            }
        }
    }
    return out;
}
