/* linkfmu.c -- the link FMU's model (the model kit's contract, modelkit/c/mk_model.h): one
 * connection's link model (linkmodel.h) as a component, for hosts that wire FMUs themselves.
 * Variables (MkVars): generated from the variable table of the application that builds it as an
 * FMU, whose docstring states the semantics; in short:
 *
 * doStep(t, h): the tick T = round(t * ticks_per_second); a sample (u) is sent at T (or, with
 * use_u_time, at round(u_time * ticks_per_second) when u_time changed since the last sample);
 * then y = the value held at T under the link model and order, age = (T - its send tick) /
 * ticks_per_second; both held over [t, t + h). */
#include <math.h>

#include "linkmodel.h"
#include "mk_model.h"

#define LINK_CAPACITY 8192   /* samples in flight at once */

struct MkState {
    lm_link link;
    lm_queue q;              /* re-attached to the arrays below before each use */
    double arr[LINK_CAPACITY];
    int64_t sent[LINK_CAPACITY];
    double vals[LINK_CAPACITY];
    double last_u_time;
    double tps;
};
const size_t mk_state_size = sizeof(struct MkState);

static int probability(double p, const char *name, MkError *err) {
    if (!(0.0 <= p && p <= 1.0)) return mk_fail(err, "%s = %s: must be a probability in [0, 1]", name, MK_REPR(p));
    return 0;
}

static int64_t ticks(double t, double tps) {
    return (int64_t)llround(t * tps);
}

static void attach(struct MkState *s) {
    lm_queue_attach(&s->q, 1, LINK_CAPACITY, s->arr, s->sent, s->vals);
}

static void output(MkVars *v, struct MkState *s, int64_t T) {
    int64_t sent;
    const double *y = lm_queue_read(&s->q, (double)T, &sent);
    v->y = y[0];
    v->age = (double)(T - sent) / s->tps;
}

int mk_setup(MkVars *v, struct MkState *s, double t0, MkError *err) {
    lm_params p;
    lm_pcg64 g;
    if (!(isfinite(v->ticks_per_second) && v->ticks_per_second >= 1.0 && v->ticks_per_second <= 1e12
          && v->ticks_per_second == floor(v->ticks_per_second)))
        return mk_fail(err, "ticks_per_second = %s: must be a whole number in [1, 1e12]", MK_REPR(v->ticks_per_second));
    if (mk_check_finite(v->delay, "delay", 1, err) || mk_check_finite(v->jitter, "jitter", 1, err)) return 1;
    if (probability(v->loss, "loss", err)) return 1;
    if (mk_check_integer(v->loss_model, "loss_model", 0, 1, err)) return 1;
    if (probability(v->p_gb, "p_gb", err) || probability(v->p_bg, "p_bg", err) ||
        probability(v->loss_good, "loss_good", err) || probability(v->loss_bad, "loss_bad", err)) return 1;
    if (v->loss_model == 1 && v->loss != 0.0)
        return mk_fail(err, "loss = %s with loss_model = 1 (gilbert-elliott): give loss_good / loss_bad instead",
                       MK_REPR(v->loss));
    if (mk_check_integer(v->delay_dist, "delay_dist", 0, 2, err)) return 1;
    if (mk_check_finite(v->delay_mean, "delay_mean", 1, err) || mk_check_finite(v->delay_std, "delay_std", 1, err) ||
        mk_check_finite(v->delay_sigma, "delay_sigma", 1, err) || mk_check_finite(v->delay_median, "delay_median", 1, err))
        return 1;
    if (v->delay_dist == 2 && !(v->delay_median > 0.0))
        return mk_fail(err, "delay_median = %s: must be > 0 with delay_dist = 2 (lognormal)", MK_REPR(v->delay_median));
    if (probability(v->spike_p, "spike_p", err) || mk_check_finite(v->spike_delay, "spike_delay", 1, err)) return 1;
    if (!(isfinite(v->spike_len) && v->spike_len >= 1.0))
        return mk_fail(err, "spike_len = %s: must be a mean length >= 1 (samples)", MK_REPR(v->spike_len));
    if (mk_check_integer(v->order, "order", 0, 1, err)) return 1;
    if (v->seed < 0) return mk_fail(err, "seed = %d: must be >= 0", v->seed);
    if (v->stream < 0) return mk_fail(err, "stream = %d: must be >= 0", v->stream);
    s->tps = v->ticks_per_second;
    p.delay_ticks = ticks(v->delay, s->tps);
    p.jitter_ticks = v->jitter * s->tps;
    p.ticks_per_second = s->tps;
    p.loss_model = v->loss_model == 1 ? LM_LOSS_GE : LM_LOSS_BERNOULLI;
    p.loss = v->loss;
    p.p_gb = v->p_gb;
    p.p_bg = v->p_bg;
    p.loss_good = v->loss_good;
    p.loss_bad = v->loss_bad;
    p.dist = v->delay_dist == 1 ? LM_DIST_NORMAL : v->delay_dist == 2 ? LM_DIST_LOGNORMAL : LM_DIST_NONE;
    p.delay_mean = v->delay_mean;
    p.delay_std = v->delay_std;
    p.delay_median = v->delay_median;
    p.delay_sigma = v->delay_sigma;
    p.trace = NULL;
    p.trace_n = 0;
    p.spike_p = v->spike_p;
    p.spike_delay = v->spike_delay;
    p.spike_len = v->spike_len;
    p.order = v->order == 1 ? LM_ORDER_FIFO : LM_ORDER_LATEST;
    p.random = p.dist != LM_DIST_NONE || p.spike_p > 0.0 || p.loss > 0.0 || p.loss_model == LM_LOSS_GE;
    lm_pcg64_seed(&g, (uint32_t)v->seed, (uint32_t)v->stream);
    if (lm_link_init(&s->link, &p, &g) != 0) return mk_fail(err, "bad link parameters");
    attach(s);
    {
        double u = v->u;
        int64_t T0 = ticks(t0, s->tps);
        lm_queue_first(&s->q, &u, T0);
        s->last_u_time = v->u_time;
        output(v, s, T0);
    }
    return 0;
}

int mk_step(MkVars *v, struct MkState *s, double t, double h, MkError *err) {
    int64_t T = ticks(t, s->tps);
    int send = 1;
    int64_t at = T;
    attach(s);
    if (v->use_u_time) {
        send = !(v->u_time == s->last_u_time);
        at = ticks(v->u_time, s->tps);
        if (send && !isfinite(v->u_time))
            return mk_fail(err, "u_time = %s: not a finite time", MK_REPR(v->u_time));
        s->last_u_time = v->u_time;
    }
    if (send) {
        double u = v->u;
        if (lm_link_push(&s->link, &s->q, at, &u) < 0)
            return mk_fail(err, "more than %d samples in flight (a delay far beyond the send period?)", LINK_CAPACITY);
    }
    output(v, s, T);
    return 0;
}
