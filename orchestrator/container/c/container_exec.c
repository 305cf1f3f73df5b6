/* container_exec.c: the container's binding to the orchestrator's C executor (cexec.h, cexec.c:
 * the same runtime the orchestrator's native runs use). The plan text of resources/container.cfg
 * (orchestrator/container/plan.py writes it) becomes the executor's cx_plan; the inner instances'
 * functions (looked up with dlsym / GetProcAddress) and buffers fill its cx_instance table; every
 * event the executor hands back is answered as the orchestrator's loop answers it. */
#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 200809L
#endif
#include "container_exec.h"
#include "cexec.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define ROW_CAP 8

typedef struct {
    char status[64], message[512], expr[512];
} cond_text;

typedef struct {
    cx_plan plan;
    cx_point *head, *cycle, *tail;
    cx_op *ops;
    cx_pub *pubs;
    cx_ring_plan *rings;
    int64_t *ring_sent;     /* per ring: the send tick of the value held before the first point */
    double **traces;        /* per ring: its trace's delays (lm_params.trace points into them) */
    cx_cond *conds;
    cond_text *texts;
    int32_t *cond_list;
    cx_expr_op *expr;
    cx_instance *insts;
    char (**out_names)[128];
    cx_exec *x;
    int done;
} ctx;

static void *alloc(size_t count, size_t size) { return calloc(count ? count : 1, size); }

#define NEED(cond, what)                                                 \
    do {                                                                 \
        if (!(cond)) {                                                   \
            snprintf(err, n, "container.cfg: plan: bad %s", what);       \
            return 0;                                                    \
        }                                                                \
    } while (0)

static int count(cfg_reader *r, const char *word, long long *v)
{
    return ct_expect(r, word) && ct_tok_long(r, v) && *v >= 0 && *v < 100000000;
}

static int parse_instance(cfg_reader *r, ctx *c, int k, char *err, size_t n)
{
    cx_instance *in = &c->insts[k];
    long long v;
    size_t j;
    uint32_t *vr;
    NEED(ct_tok_long(r, &v) && (v == 2 || v == 3), "instance FMI version");
    in->fmi = (int32_t)v;
    NEED(ct_tok_long(r, &v) && v >= 0, "inputs");
    in->n_in = (size_t)v;
    vr = (uint32_t *)alloc(in->n_in, sizeof(uint32_t));
    for (j = 0; j < in->n_in; j++) {
        NEED(ct_tok_long(r, &v), "input vr");
        vr[j] = (uint32_t)v;
    }
    in->in_vr = vr;
    NEED(ct_tok_long(r, &v) && v >= 0, "outputs");
    in->n_out = (size_t)v;
    vr = (uint32_t *)alloc(in->n_out, sizeof(uint32_t));
    c->out_names[k] = (char (*)[128])alloc(in->n_out, 128);
    for (j = 0; j < in->n_out; j++) {
        NEED(ct_tok_long(r, &v) && ct_token(r, c->out_names[k][j], 128), "output");
        vr[j] = (uint32_t)v;
    }
    in->out_vr = vr;
    in->in_buf = (double *)alloc(in->n_in, sizeof(double));
    in->out_buf = (double *)alloc(in->n_out, sizeof(double));
    NEED(ct_tok_long(r, &v) && v >= 0 && (size_t)v <= in->n_out, "recorded outputs");
    in->n_rec = (size_t)v;
    if (in->n_rec) {
        in->rows = (double *)alloc(ROW_CAP * (1 + in->n_rec), sizeof(double));
        in->row_cap = ROW_CAP;
    }
    NEED(ct_tok_long(r, &v), "first_pub");
    in->first_pub = (int32_t)v;
    NEED(ct_tok_long(r, &v), "n_pub");
    in->n_pub = (int32_t)v;
    NEED(ct_tok_long(r, &v), "first_cond");
    in->first_cond = (int32_t)v;
    NEED(ct_tok_long(r, &v), "n_cond");
    in->n_cond = (int32_t)v;
    return 1;
}

static int parse_points(cfg_reader *r, const char *word, cx_point **out, int32_t *np, char *err, size_t n)
{
    long long v, a[5];
    int32_t k;
    NEED(count(r, word, &v), word);
    *np = (int32_t)v;
    *out = (cx_point *)alloc((size_t)v, sizeof(cx_point));
    for (k = 0; k < *np; k++) {
        NEED(ct_tok_long(r, &a[0]) && ct_tok_long(r, &a[1]) && ct_tok_long(r, &a[2]) && ct_tok_long(r, &a[3]) &&
             ct_tok_long(r, &a[4]), "point");
        (*out)[k].tick = a[0];
        (*out)[k].first_op = (int32_t)a[1];
        (*out)[k].n_ops = (int32_t)a[2];
        (*out)[k].reach = a[3];
        (*out)[k].steps = (int32_t)a[4];
    }
    return 1;
}

static int parse_rest(cfg_reader *r, ctx *c, char *err, size_t n)
{
    cx_plan *p = &c->plan;
    long long v, a[5];
    int32_t k;
    if (!parse_points(r, "head", &c->head, &p->n_head, err, n) ||
        !parse_points(r, "cycle", &c->cycle, &p->n_cycle, err, n) ||
        !parse_points(r, "tail", &c->tail, &p->n_tail, err, n))
        return 0;
    NEED(count(r, "ops", &v), "ops");
    p->n_ops = (int32_t)v;
    c->ops = (cx_op *)alloc((size_t)v, sizeof(cx_op));
    for (k = 0; k < p->n_ops; k++) {
        NEED(ct_tok_long(r, &a[0]) && ct_tok_long(r, &a[1]) && ct_tok_long(r, &a[2]) && ct_tok_long(r, &a[3]) &&
             ct_tok_long(r, &a[4]) && ct_tok_double(r, &c->ops[k].h), "op");
        c->ops[k].kind = (int32_t)a[0];
        c->ops[k].inst = (int32_t)a[1];
        c->ops[k].a = a[2];
        c->ops[k].b = a[3];
        c->ops[k].c = a[4];
    }
    NEED(count(r, "pubs", &v), "pubs");
    p->n_pubs = (int32_t)v;
    c->pubs = (cx_pub *)alloc((size_t)v, sizeof(cx_pub));
    for (k = 0; k < p->n_pubs; k++) {
        NEED(ct_tok_long(r, &a[0]) && ct_tok_long(r, &a[1]), "pub");
        c->pubs[k].ring = (int32_t)a[0];
        c->pubs[k].out = (int32_t)a[1];
    }
    NEED(count(r, "rings", &v), "rings");
    p->n_rings = (int32_t)v;
    c->rings = (cx_ring_plan *)alloc((size_t)v, sizeof(cx_ring_plan));
    c->ring_sent = (int64_t *)alloc((size_t)v, sizeof(int64_t));
    c->traces = (double **)alloc((size_t)v, sizeof(double *));
    for (k = 0; k < p->n_rings; k++) {
        cx_ring_plan *rp = &c->rings[k];
        lm_params *lp = &rp->p;
        long long u[4], t[5];
        int j;
        NEED(ct_tok_long(r, &t[0]) && ct_tok_double(r, &lp->jitter_ticks) &&
             ct_tok_double(r, &lp->ticks_per_second) && ct_tok_long(r, &t[1]) && ct_tok_long(r, &t[2]) &&
             ct_tok_double(r, &lp->loss) && ct_tok_double(r, &lp->p_gb) && ct_tok_double(r, &lp->p_bg) &&
             ct_tok_double(r, &lp->loss_good) && ct_tok_double(r, &lp->loss_bad) && ct_tok_long(r, &t[3]) &&
             ct_tok_double(r, &lp->delay_mean) && ct_tok_double(r, &lp->delay_std) &&
             ct_tok_double(r, &lp->delay_median) && ct_tok_double(r, &lp->delay_sigma) &&
             ct_tok_double(r, &lp->spike_p) && ct_tok_double(r, &lp->spike_delay) &&
             ct_tok_double(r, &lp->spike_len) && ct_tok_long(r, &t[4]), "ring's link model");
        lp->delay_ticks = t[0];
        lp->random = (int)t[1];
        lp->loss_model = (int)t[2];
        lp->dist = (int)t[3];
        lp->order = (int)t[4];
        for (j = 0; j < 4; j++) NEED(ct_tok_long(r, &u[j]), "ring's generator state");
        rp->g.s_hi = (uint64_t)u[0], rp->g.s_lo = (uint64_t)u[1], rp->g.i_hi = (uint64_t)u[2];
        rp->g.i_lo = (uint64_t)u[3];
        NEED(ct_tok_long(r, &a[0]) && ct_tok_long(r, &a[1]) && ct_tok_long(r, &a[2]) &&
             ct_tok_double(r, &rp->last) && ct_tok_long(r, &a[3]) && ct_tok_long(r, &a[4]) && a[4] >= 0 &&
             a[4] < 100000000, "ring's state");
        rp->tpos = a[0], rp->spike_left = a[1], rp->bad = (int32_t)a[2];
        c->ring_sent[k] = a[3];
        lp->trace_n = a[4];
        c->traces[k] = (double *)alloc((size_t)a[4], sizeof(double));
        NEED(c->traces[k], "ring's trace (out of memory)");
        for (j = 0; j < a[4]; j++) NEED(ct_tok_double(r, &c->traces[k][j]), "ring's trace");
        lp->trace = c->traces[k];
    }
    NEED(count(r, "conds", &v), "conds");
    p->n_conds = (int32_t)v;
    c->conds = (cx_cond *)alloc((size_t)v, sizeof(cx_cond));
    c->texts = (cond_text *)alloc((size_t)v, sizeof(cond_text));
    for (k = 0; k < p->n_conds; k++) {
        cond_text *t = &c->texts[k];
        NEED(ct_tok_long(r, &a[0]) && ct_tok_long(r, &a[1]) && ct_tok_long(r, &a[2]) &&
             ct_token(r, t->status, sizeof t->status) && ct_token(r, t->message, sizeof t->message) &&
             ct_token(r, t->expr, sizeof t->expr), "condition");
        c->conds[k].after = a[0];
        c->conds[k].first = (int32_t)a[1];
        c->conds[k].n = (int32_t)a[2];
    }
    NEED(count(r, "cond_list", &v), "cond_list");
    p->n_cond_list = (int32_t)v;
    c->cond_list = (int32_t *)alloc((size_t)v, sizeof(int32_t));
    for (k = 0; k < p->n_cond_list; k++) {
        NEED(ct_tok_long(r, &a[0]), "cond_list entry");
        c->cond_list[k] = (int32_t)a[0];
    }
    NEED(count(r, "expr", &v), "expr");
    p->n_expr = (int32_t)v;
    c->expr = (cx_expr_op *)alloc((size_t)v, sizeof(cx_expr_op));
    for (k = 0; k < p->n_expr; k++) {
        NEED(ct_tok_long(r, &a[0]) && ct_tok_long(r, &a[1]) && ct_tok_long(r, &a[2]) &&
             ct_tok_double(r, &c->expr[k].value), "expression op");
        c->expr[k].op = (int32_t)a[0];
        c->expr[k].inst = (int32_t)a[1];
        c->expr[k].idx = (int32_t)a[2];
    }
    p->head = c->head; p->cycle = c->cycle; p->tail = c->tail; p->ops = c->ops; p->pubs = c->pubs;
    p->rings = c->rings; p->conds = c->conds; p->cond_list = c->cond_list; p->expr = c->expr;
    return 1;
}

static int parse_plan(ct_container *ct, ctx *c, char *text, char *err, size_t n)
{
    cfg_reader r;
    long long v[8];
    int k;
    r.p = text;
    NEED(ct_expect(&r, "cexec") && ct_tok_long(&r, &v[0]) && v[0] == CX_ABI_VERSION, "executor ABI (export the "
         "container again with this version)");
    for (k = 1; k < 8; k++) NEED(ct_tok_long(&r, &v[k]), "plan header");
    NEED(v[1] == ct->n_inner && v[2] > 0, "instance count");
    c->plan.abi = (int32_t)v[0];
    c->plan.n_inst = (int32_t)v[1];
    c->plan.base = v[2];
    c->plan.start = v[3];
    c->plan.stop = v[4];
    c->plan.T = v[5];
    c->plan.L = v[6];
    c->plan.cycles = v[7];
    c->insts = (cx_instance *)alloc((size_t)ct->n_inner, sizeof(cx_instance));
    c->out_names = (char (**)[128])alloc((size_t)ct->n_inner, sizeof(char (*)[128]));
    for (k = 0; k < ct->n_inner; k++) {
        if (!parse_instance(&r, c, k, err, n)) return 0;
        NEED(c->insts[k].n_rec == (size_t)ct->inner[k].n_rec, "recorded outputs of an instance");
    }
    return parse_rest(&r, c, err, n);
}

/* each instance's own start: its first point (the scenario's start, plus its phase if discrete) */
static void set_t0(ct_container *ct, ctx *c)
{
    int k, i;
    const cx_point *lists[3] = {c->head, c->cycle, c->tail};
    int32_t counts[3] = {c->plan.n_head, c->plan.n_cycle, c->plan.n_tail};
    int64_t offs[3] = {0, c->plan.T, 0};
    for (k = 0; k < ct->n_inner; k++) ct->inner[k].t0 = -1.0;
    for (i = 0; i < 3; i++) {
        int32_t q;
        for (q = 0; q < counts[i]; q++) {
            const cx_point *pt = &lists[i][q];
            int32_t o;
            for (o = 0; o < pt->n_ops; o++) {
                const cx_op *op = &c->ops[pt->first_op + o];
                if (op->kind == CX_OP_STEP && ct->inner[op->inst].t0 < 0.0)
                    ct->inner[op->inst].t0 = (double)(pt->tick + offs[i]) / (double)c->plan.base;
            }
        }
    }
    for (k = 0; k < ct->n_inner; k++)
        if (ct->inner[k].t0 < 0.0) ct->inner[k].t0 = (double)c->plan.start / (double)c->plan.base;
}

int cte_create(ct_container *ct, char *err, size_t n)
{
    ctx *c = (ctx *)calloc(1, sizeof(ctx));
    char *text = (char *)malloc(ct->plan_len + 1);
    int ok;
    if (!c || !text) {
        free(c);
        free(text);
        snprintf(err, n, "out of memory");
        return 0;
    }
    ct->exec = c;
    memcpy(text, ct->plan, ct->plan_len);
    text[ct->plan_len] = 0;
    ok = parse_plan(ct, c, text, err, n);
    free(text);
    if (ok) set_t0(ct, c);
    return ok;
}

void cte_free(ct_container *ct)
{
    ctx *c = (ctx *)ct->exec;
    int k;
    if (!c) return;
    if (c->x) cx_free(c->x);
    for (k = 0; c->insts && k < ct->n_inner; k++) {
        free((void *)c->insts[k].in_vr);
        free((void *)c->insts[k].out_vr);
        free(c->insts[k].in_buf);
        free(c->insts[k].out_buf);
        free(c->insts[k].rows);
        if (c->out_names) free(c->out_names[k]);
    }
    free(c->insts); free(c->out_names); free(c->head); free(c->cycle); free(c->tail); free(c->ops);
    for (k = 0; c->traces && k < c->plan.n_rings; k++) free(c->traces[k]);
    free(c->traces); free(c->ring_sent);
    free(c->pubs); free(c->rings); free(c->conds); free(c->texts); free(c->cond_list); free(c->expr);
    free(c);
    ct->exec = NULL;
}

static int get_outputs(ct_inner *in, cx_instance *ci)
{
    if (in->fmi == 3)
        return (int)in->get_f64((fmi3Instance)in->comp, ci->out_vr, ci->n_out, ci->out_buf, ci->n_out);
    return (int)in->get_real2(in->comp, ci->out_vr, ci->n_out, ci->out_buf);
}

int cte_start(ct_container *ct)
{
    ctx *c = (ctx *)ct->exec;
    char err[256];
    int k, j, st;
    for (k = 0; k < ct->n_inner; k++) {
        ct_inner *in = &ct->inner[k];
        cx_instance *ci = &c->insts[k];
        ci->name = in->name;
        ci->component = in->comp;
        ci->f.fmi2SetReal = in->set_real2;
        ci->f.fmi2DoStep = in->do_step2;
        ci->f.fmi2GetReal = in->get_real2;
        ci->f.fmi3SetFloat64 = in->set_f64;
        ci->f.fmi3DoStep = in->do_step3;
        ci->f.fmi3GetFloat64 = in->get_f64;
        st = get_outputs(in, ci);   /* the outputs after initialization: the links' first values */
        if (st > CT_WARNING) {
            ct_fail(ct, "inner instance %s: %s returned %d after initialization", in->name,
                    in->fmi == 3 ? "fmi3GetFloat64" : "fmi2GetReal", st);
            return st;
        }
        memcpy(in->cur, ci->out_buf, ci->n_rec * sizeof(double));
    }
    c->x = cx_new(&c->plan, c->insts, err, sizeof err);
    if (!c->x) {
        ct_fail(ct, "the C executor refused the plan: %s", err);
        return CT_ERROR;
    }
    for (k = 0; k < ct->n_inner; k++) {
        const cx_instance *ci = &c->insts[k];
        for (j = 0; j < ci->n_pub; j++) {
            const cx_pub *u = &c->pubs[ci->first_pub + j];
            if (cx_ring_push(c->x, u->ring, -INFINITY, c->ring_sent[u->ring], ci->out_buf[u->out])) {
                ct_fail(ct, "out of memory (the links' histories)");
                return CT_FATAL;
            }
        }
    }
    return CT_OK;
}

/* the rows the executor wrote, to the container's outputs (row time -> its tick) */
static void take_rows(ct_container *ct, ctx *c)
{
    int k;
    for (k = 0; k < ct->n_inner; k++) {
        cx_instance *ci = &c->insts[k];
        size_t r;
        for (r = 0; r < ci->n_rows; r++) {
            const double *row = ci->rows + r * (1 + ci->n_rec);
            ct_row(ct, k, (int64_t)llround(row[0] * (double)c->plan.base), row + 1);
        }
        ci->n_rows = 0;
    }
}

/* the FMU asked to end the simulation after its step (loop.ended_by_fmu): its last row, the end */
static int ended_by_fmu(ct_container *ct, ctx *c, const cx_event *ev, double t_end)
{
    ct_inner *in = &ct->inner[ev->inst];
    cx_instance *ci = &c->insts[ev->inst];
    char num[32];
    int st = get_outputs(in, ci);
    if (st > CT_WARNING) {
        ct_fail(ct, "inner instance %s: reading its outputs at the end returned %d", in->name, st);
        return st;
    }
    if (ci->n_rec) ct_row(ct, ev->inst, (int64_t)llround(t_end * (double)c->plan.base), ci->out_buf);
    ct->ended = 1;
    ct_fail(ct, "the simulation ended: inner instance %s requested the end of the simulation at t=%s s",
            in->name, ct_num(t_end, num, sizeof num));
    return CT_DISCARD;
}

static int failed(ct_container *ct, ctx *c, const cx_event *ev)
{
    ct_inner *in = &ct->inner[ev->inst];
    char num[32];
    if (ev->status == CT_DISCARD && in->fmi == 2 && !in->n_errors && in->get_bool_status2) {
        fmi2Boolean term = fmi2False;
        fmi2Real last = (double)ev->tick / (double)c->plan.base + ev->h;
        if (in->get_bool_status2(in->comp, fmi2Terminated, &term) == fmi2OK && term) {
            if (in->get_real_status2) in->get_real_status2(in->comp, fmi2LastSuccessfulTime, &last);
            return ended_by_fmu(ct, c, ev, last);
        }
    }
    if (ev->status >= CT_FATAL) in->fatal = 1;
    ct_fail(ct, "inner instance %s: %s at t=%s s returned %s%s%s", in->name, ev->call ? ev->call : "?",
            ct_num((double)ev->tick / (double)c->plan.base, num, sizeof num),
            ev->status == CT_DISCARD ? "Discard" : ev->status == CT_ERROR ? "Error" : "Fatal",
            in->last_message[0] ? ": " : "", in->last_message);
    return ev->status > CT_WARNING ? ev->status : CT_ERROR;
}

/* the executor's flag: a non-finite output (or a sum beyond 1e300, which the host decides) */
static int nonfinite(ct_container *ct, ctx *c, const cx_event *ev)
{
    const cx_instance *ci = &c->insts[ev->inst];
    char names[1024] = "", num[32];
    size_t j;
    for (j = 0; j < ci->n_out; j++)
        if (!isfinite(ci->out_buf[j]) && strlen(names) + strlen(c->out_names[ev->inst][j]) + 3 < sizeof names) {
            if (names[0]) strcat(names, ", ");
            strcat(names, c->out_names[ev->inst][j]);
        }
    if (!names[0]) return cx_accept(c->x, 1) == 0 ? CT_OK : CT_ERROR;
    ct_fail(ct, "inner instance %s: non-finite output %s after the step at t=%s s", ct->inner[ev->inst].name,
            names, ct_num((double)ev->tick / (double)c->plan.base, num, sizeof num));
    return CT_ERROR;
}

static int stopped(ct_container *ct, ctx *c, const cx_event *ev, int deferred)
{
    const cond_text *t = &c->texts[ev->cond];
    char num[32];
    const char *msg = strcmp(t->message, "-") ? t->message : "";
    ct_num((double)ev->tv / (double)c->plan.base, num, sizeof num);
    if (deferred) {
        ct_fail(ct, "stop condition '%s' at t=%s s: an operation the container does not decide (a division by "
                "zero, a domain error or an overflow, which end the orchestrator's run with an error)", t->expr, num);
        return CT_ERROR;
    }
    ct->ended = 1;
    ct_fail(ct, "the simulation ended (status %s): stop condition '%s' true at t=%s s%s%s", t->status, t->expr,
            num, msg[0] ? ": " : "", msg);
    return CT_DISCARD;
}

int cte_run_until(ct_container *ct, int64_t tick)
{
    ctx *c = (ctx *)ct->exec;
    for (;;) {
        const cx_event *ev;
        int code, st;
        if (c->done) return CT_OK;   /* every point ran: the outputs hold */
        code = cx_run(c->x, tick + 1, 0);
        take_rows(ct, c);
        ev = cx_last_event(c->x);
        switch (code) {
        case CX_DONE:
            c->done = 1;
            return CT_OK;
        case CX_PAUSED:
            return CT_OK;
        case CX_ROWS_FULL:
            continue;
        case CX_FAILED:
            return failed(ct, c, ev);
        case CX_TERMINATE:
            return ended_by_fmu(ct, c, ev, ev->t_end);
        case CX_NONFINITE:
            if ((st = nonfinite(ct, c, ev)) != CT_OK) return st;
            continue;
        case CX_STOP:
            return stopped(ct, c, ev, 0);
        case CX_DEFER:
            return stopped(ct, c, ev, 1);
        default:
            ct_fail(ct, "the C executor: %s", ev->message);
            return CT_ERROR;
        }
    }
}

/* ---- the binding's part of an FMU state: its counters and the executor's state ----------- */
size_t cte_state_size(ct_container *ct)
{
    ctx *c = (ctx *)ct->exec;
    return sizeof(int64_t) + cx_state_size(c->x);
}

int cte_state_save(ct_container *ct, unsigned char *buf, size_t n)
{
    ctx *c = (ctx *)ct->exec;
    int64_t v = c->done;
    if (n < cte_state_size(ct)) return -1;
    memcpy(buf, &v, sizeof v);
    return cx_state_save(c->x, buf + sizeof v, n - sizeof v);
}

int cte_state_load(ct_container *ct, const unsigned char *buf, size_t n)
{
    ctx *c = (ctx *)ct->exec;
    int64_t v;
    if (n < sizeof v) return -1;
    memcpy(&v, buf, sizeof v);
    c->done = (int)v;
    return cx_state_load(c->x, buf + sizeof v, n - sizeof v);
}
