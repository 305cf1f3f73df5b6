/* container_exec.c: the container's loop over the orchestrator's plan (orchestrator/container/plan.py
 * writes it): the reference loop of orchestrator/loop.py in C, call for call. Points in tick order,
 * the due instances of a point in rank order (Gauss-Seidel: each reads its inputs, then steps;
 * Jacobi: all read, then all step); a step sets the inputs, calls doStep(t, h) and gets the outputs,
 * then checks them, publishes into the links' histories, hands its row to the container and
 * evaluates the stop conditions that read it. */
#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 200809L
#endif
#include "container_exec.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct { char kind; int p, i, ring; } cx_in;

typedef struct {
    int rank, continuous, end, active, nsrc, nout, rec_n, nin, ncond;
    int64_t period, first, next;
    int64_t *src_ph, *src_per;
    unsigned *out_vr, *in_vr;
    char (*out_name)[128];
    double *vals, *in_buf, h;
    cx_in *ins;
    int *conds;
} cx_inst;

typedef struct {
    int p, i, seq;
    int64_t d;
    double *a, *v, last;
    size_t head, len, cap, k;
} cx_ring;

typedef struct { int op; double c; int a, b; } cx_tok;

typedef struct {
    int64_t after;
    char status[64], message[512], expr[512];
    int ntok;
    cx_tok *tok;
} cx_cond;

typedef struct {
    int jacobi;
    int64_t S, E, base;
    int n;
    cx_inst *in;
    int nring;
    cx_ring *rings;
    int njit;
    size_t *jit_n;
    double **jit;
    int ncond;
    cx_cond *conds;
    int *due;
    double *stack;
} cx;

enum { OP_C, OP_V, OP_NEG, OP_POS, OP_NOT, OP_TRUTH, OP_ADD, OP_SUB, OP_MUL, OP_DIV, OP_MOD, OP_POW, OP_FDIV,
       OP_LT, OP_LE, OP_GT, OP_GE, OP_EQ, OP_NE, OP_AND, OP_OR, OP_IFELSE, OP_F };

static const char *FUNCS[] = {"abs", "min", "max", "sqrt", "sin", "cos", "tan", "asin", "acos", "atan", "atan2",
                              "exp", "log", "log10", "hypot", "floor", "ceil", "degrees", "radians", "isfinite",
                              "isnan", NULL};

/* ------------------------------------------------------------------ parsing */

#define NEED(cond, what)                                                     \
    do {                                                                     \
        if (!(cond)) {                                                       \
            snprintf(err, n, "container.cfg: plan: bad %s", what);           \
            return 0;                                                        \
        }                                                                    \
    } while (0)

static void *alloc(size_t count, size_t size) { return calloc(count ? count : 1, size); }

static int parse_inst(cfg_reader *r, cx *x, cx_inst *I, char *err, size_t n)
{
    long long v[8];
    int k;
    NEED(ct_tok_long(r, &v[0]) && ct_tok_long(r, &v[1]) && ct_tok_long(r, &v[2]) && ct_tok_long(r, &v[3]) &&
         ct_tok_long(r, &v[4]) && ct_tok_long(r, &v[5]), "instance");
    I->rank = (int)v[0]; I->continuous = (int)v[1]; I->end = (int)v[2];
    I->period = v[3]; I->first = v[4]; I->nsrc = (int)v[5];
    I->h = (double)I->period / (double)x->base;
    I->src_ph = (int64_t *)alloc((size_t)I->nsrc, sizeof(int64_t));
    I->src_per = (int64_t *)alloc((size_t)I->nsrc, sizeof(int64_t));
    for (k = 0; k < I->nsrc; k++) {
        NEED(ct_tok_long(r, &v[0]) && ct_tok_long(r, &v[1]), "grid");
        I->src_ph[k] = v[0]; I->src_per[k] = v[1];
    }
    NEED(ct_tok_long(r, &v[0]) && v[0] >= 0, "outputs");
    I->nout = (int)v[0];
    I->out_vr = (unsigned *)alloc((size_t)I->nout, sizeof(unsigned));
    I->out_name = (char (*)[128])alloc((size_t)I->nout, 128);
    I->vals = (double *)alloc((size_t)I->nout, sizeof(double));
    for (k = 0; k < I->nout; k++) {
        NEED(ct_tok_long(r, &v[0]) && ct_token(r, I->out_name[k], 128), "output");
        I->out_vr[k] = (unsigned)v[0];
    }
    NEED(ct_tok_long(r, &v[0]) && ct_tok_long(r, &v[1]) && v[0] >= 0 && v[0] <= I->nout, "inputs");
    I->rec_n = (int)v[0];
    I->nin = (int)v[1];
    I->in_vr = (unsigned *)alloc((size_t)I->nin, sizeof(unsigned));
    I->in_buf = (double *)alloc((size_t)I->nin, sizeof(double));
    I->ins = (cx_in *)alloc((size_t)I->nin, sizeof(cx_in));
    for (k = 0; k < I->nin; k++) {
        char kind[4];
        NEED(ct_tok_long(r, &v[0]) && ct_token(r, kind, sizeof kind), "input");
        I->in_vr[k] = (unsigned)v[0];
        I->ins[k].kind = kind[0];
        if (kind[0] == 'd') {
            NEED(ct_tok_long(r, &v[1]) && ct_tok_long(r, &v[2]) && v[1] >= 0 && v[1] < x->n, "direct input");
            I->ins[k].p = (int)v[1]; I->ins[k].i = (int)v[2];
        } else {
            NEED(ct_tok_long(r, &v[1]) && v[1] >= 0, "linked input");
            I->ins[k].ring = (int)v[1];
        }
    }
    return 1;
}

static int parse_tokens(cfg_reader *r, cx *x, cx_cond *c, char *err, size_t n)
{
    long long v;
    int k;
    NEED(ct_tok_long(r, &v) && v > 0 && v < 100000, "condition program");
    c->ntok = 0;
    c->tok = (cx_tok *)alloc((size_t)v, sizeof(cx_tok));
    for (k = 0; k < v; k++) {
        char t[64];
        cx_tok *o = &c->tok[c->ntok++];
        static const char *ops[] = {"c", "v", "neg", "pos", "not", "truth", "+", "-", "*", "/", "%", "**", "//",
                                    "<", "<=", ">", ">=", "==", "!=", "and", "or", "ifelse", "f", NULL};
        int j;
        NEED(ct_token(r, t, sizeof t), "condition token");
        for (j = 0; ops[j] && strcmp(ops[j], t); j++) {}
        NEED(ops[j] != NULL, "condition operator");
        o->op = j;
        if (j == OP_C) {
            NEED(ct_tok_double(r, &o->c), "constant");
            k++;
        } else if (j == OP_V) {
            long long a, b;
            NEED(ct_tok_long(r, &a) && ct_tok_long(r, &b) && a >= 0 && a < x->n, "variable");
            o->a = (int)a; o->b = (int)b;
            k += 2;
        } else if (j == OP_F) {
            long long a;
            int f;
            NEED(ct_token(r, t, sizeof t) && ct_tok_long(r, &a), "function");
            for (f = 0; FUNCS[f] && strcmp(FUNCS[f], t); f++) {}
            NEED(FUNCS[f] != NULL, "function name");
            o->a = f; o->b = (int)a;
            k += 2;
        }
    }
    return 1;
}

static int parse_plan(ct_container *ct, cx *x, char *err, size_t n)
{
    cfg_reader r;
    char alg[32];
    long long v[4];
    int i, k;
    char *text = (char *)malloc(ct->plan_len + 1);
    if (!text) return 0;
    memcpy(text, ct->plan, ct->plan_len);
    text[ct->plan_len] = 0;
    r.p = text;
#define FAIL(what) do { snprintf(err, n, "container.cfg: plan: bad %s", what); free(text); return 0; } while (0)
    if (!ct_expect(&r, "algorithm") || !ct_token(&r, alg, sizeof alg) || !ct_tok_long(&r, &v[0]) ||
        !ct_tok_long(&r, &v[1]) || !ct_tok_long(&r, &v[2]) || v[2] <= 0) FAIL("algorithm line");
    x->jacobi = strcmp(alg, "jacobi") == 0;
    x->S = v[0]; x->E = v[1]; x->base = v[2];
    if (!ct_expect(&r, "instances") || !ct_tok_long(&r, &v[0]) || v[0] != ct->n_inner) FAIL("instance count");
    x->n = (int)v[0];
    x->in = (cx_inst *)alloc((size_t)x->n, sizeof(cx_inst));
    x->due = (int *)alloc((size_t)x->n, sizeof(int));
    for (i = 0; i < x->n; i++) {
        if (!parse_inst(&r, x, &x->in[i], err, n)) { free(text); return 0; }
        if (x->in[i].rec_n != ct->inner[i].n_rec) FAIL("recorded outputs");
        ct->inner[i].t0 = (double)x->in[i].first / (double)x->base;
    }
    if (!ct_expect(&r, "rings") || !ct_tok_long(&r, &v[0]) || v[0] < 0) FAIL("rings");
    x->nring = (int)v[0];
    x->rings = (cx_ring *)alloc((size_t)x->nring, sizeof(cx_ring));
    for (k = 0; k < x->nring; k++) {
        cx_ring *g = &x->rings[k];
        if (!ct_tok_long(&r, &v[0]) || !ct_tok_long(&r, &v[1]) || !ct_tok_long(&r, &v[2]) || !ct_tok_long(&r, &v[3]) ||
            v[0] < 0 || v[0] >= x->n) FAIL("ring");
        g->p = (int)v[0]; g->i = (int)v[1]; g->d = v[2]; g->seq = (int)v[3];
    }
    if (!ct_expect(&r, "jitter") || !ct_tok_long(&r, &v[0]) || v[0] < 0) FAIL("jitter");
    x->njit = (int)v[0];
    x->jit = (double **)alloc((size_t)x->njit, sizeof(double *));
    x->jit_n = (size_t *)alloc((size_t)x->njit, sizeof(size_t));
    for (k = 0; k < x->njit; k++) {
        size_t j;
        if (!ct_tok_long(&r, &v[0]) || v[0] < 0) FAIL("jitter draws");
        x->jit_n[k] = (size_t)v[0];
        x->jit[k] = (double *)alloc((size_t)v[0], sizeof(double));
        for (j = 0; j < x->jit_n[k]; j++)
            if (!ct_tok_double(&r, &x->jit[k][j])) FAIL("jitter draw");
    }
    if (!ct_expect(&r, "conditions") || !ct_tok_long(&r, &v[0]) || v[0] < 0) FAIL("conditions");
    x->ncond = (int)v[0];
    x->conds = (cx_cond *)alloc((size_t)x->ncond, sizeof(cx_cond));
    for (k = 0; k < x->ncond; k++) {
        cx_cond *c = &x->conds[k];
        if (!ct_tok_long(&r, &v[0]) || !ct_token(&r, c->status, sizeof c->status) ||
            !ct_token(&r, c->message, sizeof c->message) || !ct_token(&r, c->expr, sizeof c->expr) ||
            !parse_tokens(&r, x, c, err, n)) FAIL("condition");
        c->after = v[0];
    }
    x->stack = (double *)alloc(256, sizeof(double));
    free(text);
    return 1;
#undef FAIL
}

/* the conditions each instance's step evaluates, in the plan's order */
static void bind_conditions(cx *x)
{
    int i, k, t;
    for (i = 0; i < x->n; i++) {
        cx_inst *I = &x->in[i];
        I->conds = (int *)alloc((size_t)x->ncond, sizeof(int));
        for (k = 0; k < x->ncond; k++)
            for (t = 0; t < x->conds[k].ntok; t++)
                if (x->conds[k].tok[t].op == OP_V && x->conds[k].tok[t].a == i) {
                    I->conds[I->ncond++] = k;
                    break;
                }
    }
}

int cte_create(ct_container *ct, char *err, size_t n)
{
    cx *x = (cx *)calloc(1, sizeof(cx));
    if (!x) return 0;
    ct->exec = x;
    if (!parse_plan(ct, x, err, n)) return 0;
    bind_conditions(x);
    return 1;
}

void cte_free(ct_container *ct)
{
    cx *x = (cx *)ct->exec;
    int i;
    if (!x) return;
    for (i = 0; x->in && i < x->n; i++) {
        cx_inst *I = &x->in[i];
        free(I->src_ph); free(I->src_per); free(I->out_vr); free(I->in_vr); free(I->out_name);
        free(I->vals); free(I->in_buf); free(I->ins); free(I->conds);
    }
    for (i = 0; x->rings && i < x->nring; i++) {
        free(x->rings[i].a);
        free(x->rings[i].v);
    }
    for (i = 0; x->jit && i < x->njit; i++) free(x->jit[i]);
    for (i = 0; x->conds && i < x->ncond; i++) free(x->conds[i].tok);
    free(x->in); free(x->rings); free(x->jit); free(x->jit_n); free(x->conds); free(x->due); free(x->stack);
    free(x);
    ct->exec = NULL;
}

/* ------------------------------------------------------------------ links */

static int ring_push(cx_ring *g, double a, double v)
{
    if (g->len == g->cap) {
        size_t cap = g->cap ? 2 * g->cap : 16, k;
        double *na = (double *)malloc(cap * sizeof(double)), *nv = (double *)malloc(cap * sizeof(double));
        if (!na || !nv) { free(na); free(nv); return 0; }
        for (k = 0; k < g->len; k++) {
            na[k] = g->a[(g->head + k) % g->cap];
            nv[k] = g->v[(g->head + k) % g->cap];
        }
        free(g->a); free(g->v);
        g->a = na; g->v = nv; g->cap = cap; g->head = 0;
    }
    g->a[(g->head + g->len) % g->cap] = a;
    g->v[(g->head + g->len) % g->cap] = v;
    g->len++;
    return 1;
}

/* links.Ring.publish */
static int ring_publish(cx *x, cx_ring *g, int64_t tick, double v)
{
    double a = (double)(tick + g->d);
    if (g->seq >= 0) {
        a = a + (g->k < x->jit_n[g->seq] ? x->jit[g->seq][g->k] : 0.0);
        g->k++;
        if (a < g->last) a = g->last;
    }
    g->last = a;
    return ring_push(g, a, v);
}

/* links.Ring.read */
static double ring_read(cx_ring *g, int64_t tick)
{
    while (g->len > 1 && g->a[(g->head + 1) % g->cap] <= (double)tick) {
        g->head = (g->head + 1) % g->cap;
        g->len--;
    }
    return g->v[g->head];
}

/* ------------------------------------------------------------------ stop conditions */

static double truth(double v) { return v != 0.0 ? 1.0 : 0.0; }   /* Python: nan is true */

static double pymod(double a, double b)
{
    double m = fmod(a, b);
    if (m != 0.0) { if ((b < 0) != (m < 0)) m += b; }
    else m = copysign(0.0, b);
    return m;
}

static double pyfloordiv(double a, double b)
{
    double m = fmod(a, b), d = (a - m) / b, f;
    if (m != 0.0 && (b < 0) != (m < 0)) d -= 1.0;
    if (d == 0.0) return copysign(0.0, a / b);
    f = floor(d);
    if (d - f > 0.5) f += 1.0;
    return f;
}

static double call_func(int f, const double *a, int n)
{
    int k;
    double r;
    switch (f) {
    case 0: return fabs(a[0]);
    case 1: r = a[0]; for (k = 1; k < n; k++) if (a[k] < r) r = a[k]; return r;
    case 2: r = a[0]; for (k = 1; k < n; k++) if (a[k] > r) r = a[k]; return r;
    case 3: return sqrt(a[0]);
    case 4: return sin(a[0]);
    case 5: return cos(a[0]);
    case 6: return tan(a[0]);
    case 7: return asin(a[0]);
    case 8: return acos(a[0]);
    case 9: return atan(a[0]);
    case 10: return atan2(a[0], a[1]);
    case 11: return exp(a[0]);
    case 12: return log(a[0]);
    case 13: return log10(a[0]);
    case 14: r = 0.0; for (k = 0; k < n; k++) r = hypot(r, a[k]); return r;
    case 15: return floor(a[0]);
    case 16: return ceil(a[0]);
    case 17: return a[0] * (180.0 / 3.141592653589793);
    case 18: return a[0] * (3.141592653589793 / 180.0);
    case 19: return isfinite(a[0]) ? 1.0 : 0.0;
    default: return isnan(a[0]) ? 1.0 : 0.0;
    }
}

static int eval_cond(cx *x, const cx_cond *c)
{
    double *s = x->stack;
    int sp = 0, k;
    for (k = 0; k < c->ntok && sp < 250; k++) {
        const cx_tok *o = &c->tok[k];
        double a, b;
        switch (o->op) {
        case OP_C: s[sp++] = o->c; break;
        case OP_V: s[sp++] = x->in[o->a].vals[o->b]; break;
        case OP_NEG: s[sp - 1] = -s[sp - 1]; break;
        case OP_POS: break;
        case OP_NOT: s[sp - 1] = 1.0 - truth(s[sp - 1]); break;
        case OP_TRUTH: s[sp - 1] = truth(s[sp - 1]); break;
        case OP_IFELSE: sp -= 2; s[sp - 1] = truth(s[sp + 1]) ? s[sp - 1] : s[sp]; break;
        case OP_F: sp -= o->b; s[sp] = call_func(o->a, &s[sp], o->b); sp++; break;
        default:
            b = s[--sp];
            a = s[sp - 1];
            switch (o->op) {
            case OP_ADD: a = a + b; break;
            case OP_SUB: a = a - b; break;
            case OP_MUL: a = a * b; break;
            case OP_DIV: a = a / b; break;
            case OP_MOD: a = pymod(a, b); break;
            case OP_POW: a = pow(a, b); break;
            case OP_FDIV: a = pyfloordiv(a, b); break;
            case OP_LT: a = a < b; break;
            case OP_LE: a = a <= b; break;
            case OP_GT: a = a > b; break;
            case OP_GE: a = a >= b; break;
            case OP_EQ: a = a == b; break;
            case OP_NE: a = a != b; break;
            case OP_AND: a = truth(a) ? b : a; break;
            default: a = truth(a) ? a : b; break;     /* or */
            }
            s[sp - 1] = a;
        }
    }
    return sp > 0 && truth(s[sp - 1]) != 0.0;
}

/* ------------------------------------------------------------------ the loop */

static int64_t next_point(const cx_inst *I, int64_t t, int64_t E)
{
    int64_t best = E, nx;
    int k;
    for (k = 0; k < I->nsrc; k++) {
        int64_t ph = I->src_ph[k], per = I->src_per[k];
        nx = t < ph ? ph : ph + per * ((t - ph) / per + 1);
        if (nx < best) best = nx;
    }
    return best;
}

static int get_outputs(ct_inner *in, cx_inst *I)
{
    if (in->fmi == 3)
        return (int)in->get_f64((fmi3Instance)in->comp, I->out_vr, (size_t)I->nout, I->vals, (size_t)I->nout);
    return (int)in->get_real2(in->comp, I->out_vr, (size_t)I->nout, I->vals);
}

int cte_start(ct_container *ct)
{
    cx *x = (cx *)ct->exec;
    int i, k, st;
    for (i = 0; i < x->n; i++) {
        cx_inst *I = &x->in[i];
        st = get_outputs(&ct->inner[i], I);
        if (st > CT_WARNING) {
            ct_fail(ct, "inner instance %s: %s returned %d after initialization", ct->inner[i].name,
                    ct->inner[i].fmi == 3 ? "fmi3GetFloat64" : "fmi2GetReal", st);
            return st;
        }
        memcpy(ct->inner[i].cur, I->vals, (size_t)I->rec_n * sizeof(double));
        I->next = I->first;
        I->active = I->first < x->E;
    }
    for (k = 0; k < x->nring; k++) {   /* before the first arrival: the value after initialization */
        cx_ring *g = &x->rings[k];
        g->last = -INFINITY;
        if (!ring_push(g, -INFINITY, x->in[g->p].vals[g->i])) return CT_FATAL;
    }
    return CT_OK;
}

static void read_inputs(cx *x, cx_inst *I, int64_t t)
{
    int j;
    for (j = 0; j < I->nin; j++) {
        const cx_in *s = &I->ins[j];
        I->in_buf[j] = s->kind == 'd' ? x->in[s->p].vals[s->i] : ring_read(&x->rings[s->ring], t);
    }
}

static int failed(ct_container *ct, ct_inner *in, const char *call, int st, double tf)
{
    if (st >= CT_FATAL) in->fatal = 1;
    char num[32];
    ct_fail(ct, "inner instance %s: %s at t=%s s returned %s%s%s", in->name, call, ct_num(tf, num, sizeof num),
            st == CT_DISCARD ? "Discard" : st == CT_ERROR ? "Error" : "Fatal",
            in->last_message[0] ? ": " : "", in->last_message);
    return st;
}

/* the FMU asked to end the simulation after its step at t (loop.ended_by_fmu) */
static int ended_by_fmu(ct_container *ct, int i, int64_t t, double t_end)
{
    cx *x = (cx *)ct->exec;
    cx_inst *I = &x->in[i];
    int st = get_outputs(&ct->inner[i], I);
    if (st > CT_WARNING) return failed(ct, &ct->inner[i], "get outputs", st, t_end);
    ct_row(ct, i, I->end ? (int64_t)floor(t_end * (double)x->base + 0.5) : t, I->vals);
    char num[32];
    ct->ended = 1;
    ct_fail(ct, "the simulation ended: inner instance %s requested the end of the simulation at t=%s s",
            ct->inner[i].name, ct_num(I->end ? t_end : (double)t / (double)x->base, num, sizeof num));
    return CT_DISCARD;
}

static int do_step(ct_container *ct, int i, int64_t t, double tf, double h)
{
    cx *x = (cx *)ct->exec;
    cx_inst *I = &x->in[i];
    ct_inner *in = &ct->inner[i];
    int st;
    if (in->fmi == 3) {
        fmi3Boolean ev = 0, term = 0, early = 0;
        fmi3Float64 last = 0.0;
        if (I->nin && (st = (int)in->set_f64((fmi3Instance)in->comp, I->in_vr, (size_t)I->nin, I->in_buf,
                                              (size_t)I->nin)) > CT_WARNING)
            return failed(ct, in, "fmi3SetFloat64", st, tf);
        st = (int)in->do_step3((fmi3Instance)in->comp, tf, h, fmi3True, &ev, &term, &early, &last);
        if (st > CT_WARNING) return failed(ct, in, "fmi3DoStep", st, tf);
        if (term) return ended_by_fmu(ct, i, t, early ? last : tf + h);
        st = get_outputs(in, I);
        if (st > CT_WARNING) return failed(ct, in, "fmi3GetFloat64", st, tf);
        return CT_OK;
    }
    if (I->nin && (st = (int)in->set_real2(in->comp, I->in_vr, (size_t)I->nin, I->in_buf)) > CT_WARNING)
        return failed(ct, in, "fmi2SetReal", st, tf);
    st = (int)in->do_step2(in->comp, tf, h, fmi2True);
    if (st > CT_WARNING) {
        fmi2Boolean term = fmi2False;
        fmi2Real last = tf + h;
        if (st == CT_DISCARD && !in->n_errors && in->get_bool_status2 &&
            in->get_bool_status2(in->comp, fmi2Terminated, &term) == fmi2OK && term) {
            if (in->get_real_status2) in->get_real_status2(in->comp, fmi2LastSuccessfulTime, &last);
            return ended_by_fmu(ct, i, t, last);
        }
        return failed(ct, in, "fmi2DoStep", st, tf);
    }
    st = get_outputs(in, I);
    if (st > CT_WARNING) return failed(ct, in, "fmi2GetReal", st, tf);
    return CT_OK;
}

/* loop.step: the step of instance i at point t and what follows it */
static int step(ct_container *ct, int i, int64_t t)
{
    cx *x = (cx *)ct->exec;
    cx_inst *I = &x->in[i];
    int64_t nt = I->continuous ? next_point(I, t, x->E) : t + I->period, tv;
    double tf = (double)t / (double)x->base;
    int st, k;
    st = do_step(ct, i, t, tf, I->continuous ? (double)(nt - t) / (double)x->base : I->h);
    if (st > CT_WARNING) return st;
    tv = (I->continuous || I->end) ? nt : t;
    for (k = 0; k < I->nout; k++) {
        if (!isfinite(I->vals[k])) {
            char names[1024] = "";
            int m;
            for (m = 0; m < I->nout; m++)
                if (!isfinite(I->vals[m]) && strlen(names) + strlen(I->out_name[m]) + 3 < sizeof names) {
                    if (names[0]) strcat(names, ", ");
                    strcat(names, I->out_name[m]);
                }
            char num[32];
            ct_fail(ct, "inner instance %s: non-finite output %s after the step at t=%s s",
                    ct->inner[i].name, names, ct_num(tf, num, sizeof num));
            return CT_ERROR;
        }
    }
    for (k = 0; k < x->nring; k++)
        if (x->rings[k].p == i && !ring_publish(x, &x->rings[k], tv, I->vals[x->rings[k].i])) return CT_FATAL;
    if (I->rec_n) ct_row(ct, i, tv, I->vals);
    for (k = 0; k < I->ncond; k++) {
        const cx_cond *c = &x->conds[I->conds[k]];
        if (tv >= c->after && eval_cond(x, c)) {
            char num[32];
            ct->ended = 1;
            ct_fail(ct, "the simulation ended (status %s): stop condition '%s' true at t=%s s%s%s", c->status,
                    c->expr, ct_num((double)tv / (double)x->base, num, sizeof num),
                    strcmp(c->message, "-") ? ": " : "", strcmp(c->message, "-") ? c->message : "");
            return CT_DISCARD;
        }
    }
    I->active = nt < x->E;
    I->next = nt;
    return CT_OK;
}

int cte_run_until(ct_container *ct, int64_t tick)
{
    cx *x = (cx *)ct->exec;
    for (;;) {
        int64_t t = INT64_MAX;
        int i, j, nd = 0, st;
        for (i = 0; i < x->n; i++)
            if (x->in[i].active && x->in[i].next < t) t = x->in[i].next;
        if (t == INT64_MAX || t > tick) return CT_OK;
        for (i = 0; i < x->n; i++)   /* the due instances in rank order */
            if (x->in[i].active && x->in[i].next == t) {
                for (j = nd++; j > 0 && x->in[x->due[j - 1]].rank > x->in[i].rank; j--) x->due[j] = x->due[j - 1];
                x->due[j] = i;
            }
        if (x->jacobi) {
            for (j = 0; j < nd; j++) read_inputs(x, &x->in[x->due[j]], t);
            for (j = 0; j < nd; j++)
                if ((st = step(ct, x->due[j], t)) > CT_WARNING) return st;
        } else {
            for (j = 0; j < nd; j++) {
                read_inputs(x, &x->in[x->due[j]], t);
                if ((st = step(ct, x->due[j], t)) > CT_WARNING) return st;
            }
        }
    }
}
