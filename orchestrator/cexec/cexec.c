/* cexec.c: the C executor of the orchestrator's schedule (contract and op semantics: cexec.h).

   Every operation is the reference loop's (orchestrator/loop.py ``read`` / ``step`` /
   ``after_step``, links.py ``Ring``, the backends' fmi2.py / fmi3.py ``_step``), in the same
   order with the same values; compiled with -ffp-contract=off (no fused multiply-add), so
   the arithmetic is the host's, bit for bit. */
#include "cexec.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    lm_link L;
    lm_queue q;
} ring;

struct cx_exec {
    const cx_plan *p;
    cx_instance *I;
    ring *rings;
    double *stack;
    int seg;                 /* 0 head, 1 cycle, 2 tail, 3 done */
    int64_t k;               /* the cycle repetition */
    int32_t pt;              /* the point within the segment */
    int32_t op;              /* the op within the point (the next one to run) */
    int32_t stage;           /* within a step op: 0 not begun, 1 after the non-finite check,
                                2 + m: at condition m */
    int32_t stepped;         /* the current point stepped something so far */
    int pending;             /* CX_NONFINITE / CX_DEFER waiting for cx_accept, else 0 */
    int ended;               /* a failure, a stop condition or CX_DONE was returned */
    int64_t t_reached, points, last_tick;
    cx_event ev;
};

static const char *CALL2[] = {"fmi2SetReal", "fmi2DoStep", "fmi2GetReal"};
static const char *CALL3[] = {"fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64"};

CX_EXPORT int cx_abi_version(void) { return CX_ABI_VERSION; }

/* ---- stop expressions: Python's float semantics; -1 where Python would raise --------- */
static int is_odd_integer(double x) { return fmod(fabs(x), 2.0) == 1.0; }

static int py_pow(double iv, double iw, double *out)   /* CPython float_pow, finite operands */
{
    int negate = 0;
    if (iw == 0.0) { *out = 1.0; return 0; }
    if (iv == 0.0) {
        if (iw < 0.0) return -1;                   /* ZeroDivisionError */
        *out = is_odd_integer(iw) ? iv : 0.0;
        return 0;
    }
    if (iv < 0.0) {
        if (iw != floor(iw)) return -1;            /* a complex result */
        iv = -iv;
        negate = is_odd_integer(iw);
    }
    if (iv == 1.0) { *out = negate ? -1.0 : 1.0; return 0; }
    double ix = pow(iv, iw);
    if (isinf(ix)) return -1;                      /* OverflowError */
    *out = negate ? -ix : ix;
    return 0;
}

static int py_mod(double vx, double wx, double *out)   /* CPython float_rem */
{
    if (wx == 0.0) return -1;
    double mod = fmod(vx, wx);
    if (mod) {
        if ((wx < 0) != (mod < 0)) mod += wx;
    } else {
        mod = copysign(0.0, wx);
    }
    *out = mod;
    return 0;
}

static int py_floordiv(double vx, double wx, double *out)   /* CPython _float_div_mod */
{
    if (wx == 0.0) return -1;
    double mod = fmod(vx, wx), div = (vx - mod) / wx, floordiv;
    if (mod) {
        if ((wx < 0) != (mod < 0)) div -= 1.0;
    }
    if (div) {
        floordiv = floor(div);
        if (div - floordiv > 0.5) floordiv += 1.0;
    } else {
        floordiv = copysign(0.0, vx / wx);
    }
    *out = floordiv;
    return 0;
}

static int math1(int op, double x, double *out)   /* CPython math_1: error -> -1 */
{
    double r;
    switch (op) {
    case CX_E_SQRT: r = sqrt(x); break;
    case CX_E_SIN: r = sin(x); break;
    case CX_E_COS: r = cos(x); break;
    case CX_E_TAN: r = tan(x); break;
    case CX_E_ASIN: r = asin(x); break;
    case CX_E_ACOS: r = acos(x); break;
    case CX_E_ATAN: r = atan(x); break;
    case CX_E_EXP: r = exp(x); break;
    case CX_E_LOG:
        if (isfinite(x) && x <= 0.0) return -1;   /* m_log: a domain error */
        r = log(x);
        break;
    case CX_E_LOG10:
        if (isfinite(x) && x <= 0.0) return -1;
        r = log10(x);
        break;
    default: return -1;
    }
    if (isnan(r) && !isnan(x)) return -1;
    if (isinf(r) && isfinite(x)) return -1;
    *out = r;
    return 0;
}

/* A binary operator of the stack machine on (a, b): 0 and *out, or -1 where Python raises. */
static int binop(int op, double a, double b, double *out)
{
    double r;
    switch (op) {
    case CX_E_ADD: r = a + b; break;
    case CX_E_SUB: r = a - b; break;
    case CX_E_MUL: r = a * b; break;
    case CX_E_DIV:
        if (b == 0.0) return -1;
        r = a / b;
        break;
    case CX_E_MOD: if (py_mod(a, b, &r)) return -1; break;
    case CX_E_FLOORDIV: if (py_floordiv(a, b, &r)) return -1; break;
    case CX_E_POW:
        if (!isfinite(a) || !isfinite(b)) return -1;
        if (py_pow(a, b, &r)) return -1;
        break;
    case CX_E_LT: r = a < b; break;
    case CX_E_LE: r = a <= b; break;
    case CX_E_GT: r = a > b; break;
    case CX_E_GE: r = a >= b; break;
    case CX_E_EQ: r = a == b; break;
    case CX_E_NE: r = a != b; break;
    case CX_E_ATAN2:   /* CPython m_atan2 for finite operands: atan2(y = a, x = b) */
        if (!isfinite(a) || !isfinite(b)) return -1;
        if (a == 0.0)
            r = copysign(1.0, b) == 1.0 ? copysign(0.0, a) : copysign(3.14159265358979323846, a);
        else
            r = atan2(a, b);
        break;
    default: return -1;
    }
    *out = r;
    return 0;
}

/* 1 true, 0 false, -1 the host decides */
static int eval(cx_exec *x, const cx_cond *c)
{
    const cx_expr_op *e = x->p->expr + c->first;
    double *s = x->stack;
    int sp = 0;
    for (int32_t pc = 0; pc < c->n; pc++) {
        const cx_expr_op *o = &e[pc];
        double a, b, r;
        switch (o->op) {
        case CX_E_CONST: s[sp++] = o->value; continue;
        case CX_E_VAR: s[sp++] = x->I[o->inst].out_buf[o->idx]; continue;
        case CX_E_NEG: s[sp - 1] = -s[sp - 1]; continue;
        case CX_E_NOT: s[sp - 1] = s[sp - 1] == 0.0 ? 1.0 : 0.0; continue;
        case CX_E_JUMP_IF_FALSE_OR_POP:
            if (s[sp - 1] == 0.0) pc = o->idx - 1; else sp--;
            continue;
        case CX_E_JUMP_IF_TRUE_OR_POP:
            if (s[sp - 1] != 0.0) pc = o->idx - 1; else sp--;
            continue;
        case CX_E_POP_JUMP_IF_FALSE:
            if (s[--sp] == 0.0) pc = o->idx - 1;
            continue;
        case CX_E_JUMP: pc = o->idx - 1; continue;
        case CX_E_ABS: s[sp - 1] = fabs(s[sp - 1]); continue;
        case CX_E_FLOOR: case CX_E_CEIL:
            if (!isfinite(s[sp - 1])) return -1;
            s[sp - 1] = o->op == CX_E_FLOOR ? floor(s[sp - 1]) : ceil(s[sp - 1]);
            continue;
        case CX_E_DEGREES: s[sp - 1] = s[sp - 1] * (180.0 / 3.14159265358979323846); continue;
        case CX_E_RADIANS: s[sp - 1] = s[sp - 1] * (3.14159265358979323846 / 180.0); continue;
        case CX_E_ISFINITE: s[sp - 1] = isfinite(s[sp - 1]) ? 1.0 : 0.0; continue;
        case CX_E_ISNAN: s[sp - 1] = isnan(s[sp - 1]) ? 1.0 : 0.0; continue;
        case CX_E_SQRT: case CX_E_SIN: case CX_E_COS: case CX_E_TAN: case CX_E_ASIN:
        case CX_E_ACOS: case CX_E_ATAN: case CX_E_EXP: case CX_E_LOG: case CX_E_LOG10:
            if (math1(o->op, s[sp - 1], &r)) return -1;
            s[sp - 1] = r;
            continue;
        case CX_E_MIN: case CX_E_MAX: {
            int n = o->idx;
            double cur = s[sp - n];
            for (int i = 1; i < n; i++) {
                double v = s[sp - n + i];
                if (o->op == CX_E_MIN ? v < cur : v > cur) cur = v;
            }
            sp -= n;
            s[sp++] = cur;
            continue;
        }
        default: break;
        }
        /* binary operators */
        b = s[--sp];
        a = s[sp - 1];
        if (binop(o->op, a, b, &r)) return -1;
        s[sp - 1] = r;
    }
    return s[sp - 1] != 0.0;
}

/* ---- the executor -------------------------------------------------------------------- */
static void set_event(cx_exec *x, int result, int32_t inst, int64_t tick)
{
    x->ev.result = result;
    x->ev.inst = inst;
    x->ev.name = inst >= 0 ? x->I[inst].name : NULL;
    x->ev.tick = tick;
}

static int fail(cx_exec *x, const cx_op *o, int64_t tick, int which, int st)
{
    const cx_instance *in = &x->I[o->inst];
    set_event(x, CX_FAILED, o->inst, tick);
    x->ev.call = in->fmi == 3 ? CALL3[which] : CALL2[which];
    x->ev.status = st;
    x->ev.h = o->h;
    x->ended = 1;
    return CX_FAILED;
}

/* The step's FMI calls (fmi2.py / fmi3.py ``_step``: SetReal when there are inputs, DoStep,
   GetReal; a status > Warning stops at once): CX_DONE and *worst, or the code to return. */
static int calls(cx_exec *x, const cx_op *o, int64_t tick, int *worst)
{
    cx_instance *in = &x->I[o->inst];
    double tf = (double)tick / (double)x->p->base;
    int st;
    if (in->fmi == 3) {
        fmi3Boolean event = fmi3False, term = fmi3False, early = fmi3False;
        fmi3Float64 last = 0.0;
        if (in->n_in) {
            st = in->f.fmi3SetFloat64(in->component, in->in_vr, in->n_in, in->in_buf, in->n_in);
            if (st > 1) return fail(x, o, tick, 0, st);
            *worst = st;
        }
        st = in->f.fmi3DoStep(in->component, tf, o->h, fmi3True, &event, &term, &early, &last);
        if (st > 1) return fail(x, o, tick, 1, st);
        if (term) {
            set_event(x, CX_TERMINATE, o->inst, tick);
            x->ev.call = CALL3[1];
            x->ev.status = st;
            x->ev.h = o->h;
            x->ev.t_end = early ? last : tf + o->h;
            x->ended = 1;
            return CX_TERMINATE;
        }
        if (st > *worst) *worst = st;
        st = in->f.fmi3GetFloat64(in->component, in->out_vr, in->n_out, in->out_buf, in->n_out);
        if (st > 1) return fail(x, o, tick, 2, st);
    } else {
        if (in->n_in) {
            st = in->f.fmi2SetReal(in->component, in->in_vr, in->n_in, in->in_buf);
            if (st > 1) return fail(x, o, tick, 0, st);
            *worst = st;
        }
        st = in->f.fmi2DoStep(in->component, tf, o->h, fmi2True);
        if (st > 1) return fail(x, o, tick, 1, st);
        if (st > *worst) *worst = st;
        st = in->f.fmi2GetReal(in->component, in->out_vr, in->n_out, in->out_buf);
        if (st > 1) return fail(x, o, tick, 2, st);
    }
    if (st > *worst) *worst = st;
    return CX_DONE;
}

/* The step op from its stage: CX_DONE (the op is complete) or the code to return. */
static int step(cx_exec *x, const cx_op *o, int64_t tick)
{
    const cx_plan *p = x->p;
    cx_instance *in = &x->I[o->inst];
    int64_t tv = tick + o->a;
    if (x->stage == 0) {
        if (in->rows && in->n_rows >= in->row_cap) {
            set_event(x, CX_ROWS_FULL, o->inst, tick);
            return CX_ROWS_FULL;
        }
        int worst = 0;
        int r = calls(x, o, tick, &worst);
        if (r != CX_DONE)
            return r;
        in->steps++;
        x->stage = 1;
        double s = 0.0;
        for (size_t i = 0; i < in->n_out; i++)
            s += in->out_buf[i];
        /* s non-finite: the host's check fails; |s| > 1e300: it may (a sum that compensates
           rounding can round a finite s near the largest double up to inf): it decides */
        if (s - s != 0.0 || s > 1e300 || s < -1e300) {
            set_event(x, CX_NONFINITE, o->inst, tick);
            x->ev.tv = tv;
            x->ev.status = worst;
            x->ev.h = o->h;
            x->pending = CX_NONFINITE;
            return CX_NONFINITE;
        }
    }
    if (x->stage == 1) {
        for (int32_t m = 0; m < in->n_pub; m++) {
            const cx_pub *pb = &p->pubs[in->first_pub + m];
            ring *rg = &x->rings[pb->ring];
            if (lm_link_push(&rg->L, &rg->q, tv, &in->out_buf[pb->out]) < 0) {
                set_event(x, CX_ERROR, o->inst, tick);
                snprintf(x->ev.message, sizeof x->ev.message, "%s: out of memory for a history", in->name);
                x->ended = 1;
                return CX_ERROR;
            }
        }
        if (in->rows) {
            double *r = in->rows + in->n_rows * (1 + in->n_rec);
            r[0] = (double)tv / (double)p->base;
            memcpy(r + 1, in->out_buf, in->n_rec * sizeof(double));
            in->n_rows++;
        }
        x->stage = 2;
    }
    for (int32_t m = x->stage - 2; m < in->n_cond; m++) {
        int32_t ci = p->cond_list[in->first_cond + m];
        const cx_cond *c = &p->conds[ci];
        x->stage = 2 + m;
        if (tv < c->after)
            continue;
        int v = eval(x, c);
        if (v == 0)
            continue;
        set_event(x, v > 0 ? CX_STOP : CX_DEFER, o->inst, tick);
        x->ev.tv = tv;
        x->ev.cond = ci;
        if (v > 0) {
            x->ended = 1;
            return CX_STOP;
        }
        x->pending = CX_DEFER;
        return CX_DEFER;
    }
    x->stage = 0;
    return CX_DONE;
}

static const cx_point *point_at(const cx_exec *x, int64_t *tick)
{
    const cx_plan *p = x->p;
    for (;;) {
        switch (x->seg) {
        case 0:
            if (x->pt < p->n_head) { *tick = p->head[x->pt].tick; return &p->head[x->pt]; }
            break;
        case 1:
            if (x->k < p->cycles && x->pt < p->n_cycle) {
                *tick = p->T + x->k * p->L + p->cycle[x->pt].tick;
                return &p->cycle[x->pt];
            }
            break;
        case 2:
            if (x->pt < p->n_tail) { *tick = p->tail[x->pt].tick; return &p->tail[x->pt]; }
            break;
        default:
            return NULL;
        }
        ((cx_exec *)x)->seg++;
        ((cx_exec *)x)->pt = 0;
    }
}

static void advance(cx_exec *x)
{
    x->pt++;
    if (x->seg == 1 && x->pt >= x->p->n_cycle) {
        x->k++;
        if (x->k < x->p->cycles) x->pt = 0;
    }
}

CX_EXPORT int cx_run(cx_exec *x, int64_t until_tick, int64_t max_points)
{
    const cx_plan *p = x->p;
    int64_t done = 0;
    if (x->ended || x->pending) {
        set_event(x, CX_ERROR, -1, 0);
        snprintf(x->ev.message, sizeof x->ev.message, x->ended ? "cx_run after the run ended"
                 : "cx_run while an event waits for cx_accept");
        return CX_ERROR;
    }
    for (;;) {
        int64_t tick;
        const cx_point *pt = point_at(x, &tick);
        if (pt == NULL) {
            set_event(x, CX_DONE, -1, p->stop);
            x->ended = 1;
            return CX_DONE;
        }
        if (x->op == 0 && x->stage == 0) {
            if (tick >= until_tick || (max_points > 0 && done >= max_points)) {
                set_event(x, CX_PAUSED, -1, tick);
                return CX_PAUSED;
            }
        }
        for (; x->op < pt->n_ops; x->op++) {
            const cx_op *o = &p->ops[pt->first_op + x->op];
            cx_instance *in = &x->I[o->inst];
            if (o->kind == CX_OP_COPY) {
                in->in_buf[o->a] = x->I[o->b].out_buf[o->c];
            } else if (o->kind == CX_OP_RING) {
                in->in_buf[o->a] = *lm_queue_read(&x->rings[o->b].q, (double)tick, NULL);
            } else if (o->kind == CX_OP_AGE) {
                int64_t sent;
                lm_queue_read(&x->rings[o->b].q, (double)tick, &sent);
                in->in_buf[o->a] = (double)(tick - sent) / (double)p->base;
            } else {
                int r = step(x, o, tick);
                if (r != CX_DONE)
                    return r;
            }
        }
        if (pt->steps && tick + pt->reach > x->t_reached)
            x->t_reached = tick + pt->reach;
        x->op = 0;
        x->points++;
        x->last_tick = tick;
        done++;
        advance(x);
    }
}

CX_EXPORT int cx_accept(cx_exec *x, int value)
{
    if (!x->pending)
        return -1;
    if (x->pending == CX_NONFINITE) {
        if (!value) { x->ended = 1; x->pending = 0; return 0; }
    } else {   /* CX_DEFER */
        if (value) { x->ended = 1; x->pending = 0; return 0; }
        x->stage++;   /* the next condition */
    }
    x->pending = 0;
    return 0;
}

static int check(const cx_plan *p, const cx_instance *I, char *err, size_t errlen)
{
#define BAD(...) do { if (err && errlen) snprintf(err, errlen, __VA_ARGS__); return -1; } while (0)
    if (p->abi != CX_ABI_VERSION) BAD("plan ABI %d, executor %d", p->abi, CX_ABI_VERSION);
    if (p->base <= 0) BAD("base %lld <= 0", (long long)p->base);
    for (int32_t i = 0; i < p->n_inst; i++) {
        const cx_instance *in = &I[i];
        if (in->fmi == 2) {
            if (!in->f.fmi2SetReal || !in->f.fmi2DoStep || !in->f.fmi2GetReal)
                BAD("%s: an FMI 2.0 function pointer is NULL", in->name);
        } else if (in->fmi == 3) {
            if (!in->f.fmi3SetFloat64 || !in->f.fmi3DoStep || !in->f.fmi3GetFloat64)
                BAD("%s: an FMI 3.0 function pointer is NULL", in->name);
        } else {
            BAD("%s: FMI version %d", in->name, in->fmi);
        }
        if (in->n_rec > in->n_out) BAD("%s: n_rec > n_out", in->name);
        if (in->rows && in->row_cap == 0) BAD("%s: a row buffer of 0 rows", in->name);
        if (in->first_pub < 0 || in->first_pub + in->n_pub > p->n_pubs) BAD("%s: publications out of range", in->name);
        if (in->first_cond < 0 || in->first_cond + in->n_cond > p->n_cond_list) BAD("%s: conditions out of range", in->name);
    }
    const cx_point *segs[3] = {p->head, p->cycle, p->tail};
    int32_t ns[3] = {p->n_head, p->n_cycle, p->n_tail};
    for (int s = 0; s < 3; s++)
        for (int32_t k = 0; k < ns[s]; k++) {
            const cx_point *pt = &segs[s][k];
            if (pt->first_op < 0 || pt->first_op + pt->n_ops > p->n_ops) BAD("point %d of segment %d: ops out of range", k, s);
        }
    for (int32_t k = 0; k < p->n_ops; k++) {
        const cx_op *o = &p->ops[k];
        if (o->inst < 0 || o->inst >= p->n_inst) BAD("op %d: instance %d", k, o->inst);
        const cx_instance *in = &I[o->inst];
        if (o->kind == CX_OP_COPY) {
            if (o->a < 0 || (size_t)o->a >= in->n_in || o->b < 0 || o->b >= p->n_inst || o->c < 0
                || (size_t)o->c >= I[o->b].n_out)
                BAD("op %d: a copy out of range", k);
        } else if (o->kind == CX_OP_RING || o->kind == CX_OP_AGE) {
            if (o->a < 0 || (size_t)o->a >= in->n_in || o->b < 0 || o->b >= p->n_rings) BAD("op %d: a ring read out of range", k);
        } else if (o->kind != CX_OP_STEP) {
            BAD("op %d: kind %d", k, o->kind);
        }
    }
    for (int32_t k = 0; k < p->n_pubs; k++)
        if (p->pubs[k].ring < 0 || p->pubs[k].ring >= p->n_rings) BAD("publication %d: ring out of range", k);
    for (int32_t k = 0; k < p->n_cond_list; k++)
        if (p->cond_list[k] < 0 || p->cond_list[k] >= p->n_conds) BAD("condition list %d out of range", k);
    for (int32_t k = 0; k < p->n_conds; k++) {
        const cx_cond *c = &p->conds[k];
        if (c->first < 0 || c->n <= 0 || c->first + c->n > p->n_expr) BAD("condition %d: ops out of range", k);
        for (int32_t j = 0; j < c->n; j++) {
            const cx_expr_op *e = &p->expr[c->first + j];
            if (e->op == CX_E_VAR && (e->inst < 0 || e->inst >= p->n_inst || e->idx < 0 || (size_t)e->idx >= I[e->inst].n_out))
                BAD("condition %d: a variable out of range", k);
        }
    }
    return 0;
#undef BAD
}

CX_EXPORT cx_exec *cx_new(const cx_plan *plan, cx_instance *insts, char *err, size_t errlen)
{
    if (check(plan, insts, err, errlen))
        return NULL;
    cx_exec *x = calloc(1, sizeof *x);
    int32_t depth = 1;
    for (int32_t k = 0; k < plan->n_conds; k++)
        if (plan->conds[k].n > depth) depth = plan->conds[k].n;
    if (x) {
        x->p = plan;
        x->rings = calloc(plan->n_rings ? (size_t)plan->n_rings : 1, sizeof(ring));
        x->stack = malloc((size_t)depth * sizeof(double));
    }
    if (!x || !x->rings || !x->stack) {
        if (err && errlen) snprintf(err, errlen, "out of memory");
        cx_free(x);
        return NULL;
    }
    for (int32_t k = 0; k < plan->n_rings; k++) {
        const cx_ring_plan *rp = &plan->rings[k];
        lm_link_resume(&x->rings[k].L, &rp->p, &rp->g, rp->tpos, rp->spike_left, rp->bad, rp->last);
        if (lm_queue_init(&x->rings[k].q, 1, 16)) {
            if (err && errlen) snprintf(err, errlen, "out of memory");
            cx_free(x);
            return NULL;
        }
    }
    x->p = plan;
    x->I = insts;
    x->t_reached = plan->start;
    x->last_tick = plan->start;
    x->ev.inst = -1;
    return x;
}

CX_EXPORT int cx_ring_push(cx_exec *x, int32_t r, double arrival, int64_t sent, double value)
{
    if (r < 0 || r >= x->p->n_rings) return -1;
    lm_queue *q = &x->rings[r].q;
    if (q->len == 0)
        return lm_queue_first(q, &value, sent);
    return lm_queue_push(q, x->p->rings[r].p.order, arrival, sent, &value);
}

CX_EXPORT int cx_condition(cx_exec *x, int32_t cond)
{
    if (cond < 0 || cond >= x->p->n_conds) return -2;
    return eval(x, &x->p->conds[cond]);
}

CX_EXPORT const cx_event *cx_last_event(const cx_exec *x) { return &x->ev; }

CX_EXPORT int64_t cx_next_tick(const cx_exec *x)
{
    int64_t tick;
    return point_at(x, &tick) ? tick : x->p->stop;
}

CX_EXPORT int64_t cx_t_reached(const cx_exec *x) { return x->t_reached; }

CX_EXPORT int64_t cx_points(const cx_exec *x) { return x->points; }

CX_EXPORT int64_t cx_last_tick(const cx_exec *x) { return x->last_tick; }

/* ---- the executor's state between two points (cexec.h: cx_state_size / save / load) -------- */
typedef struct {
    unsigned char *p;        /* NULL: only count */
    size_t n, cap;
} sbuf;

static void put(sbuf *b, const void *v, size_t n)
{
    if (b->p && b->n + n <= b->cap) memcpy(b->p + b->n, v, n);
    b->n += n;
}

static void put_i(sbuf *b, int64_t v) { put(b, &v, sizeof v); }
static void put_d(sbuf *b, double v) { put(b, &v, sizeof v); }

static size_t state_write(const cx_exec *x, unsigned char *buf, size_t cap)
{
    sbuf b = {buf, 0, cap};
    const cx_plan *p = x->p;
    put_i(&b, 0x63786578);       /* 'cxex' */
    put_i(&b, CX_ABI_VERSION);
    put_i(&b, p->n_inst);
    put_i(&b, p->n_rings);
    put_i(&b, x->seg);
    put_i(&b, x->k);
    put_i(&b, x->pt);
    put_i(&b, x->stepped);
    put_i(&b, x->ended);
    put_i(&b, x->t_reached);
    put_i(&b, x->points);
    put_i(&b, x->last_tick);
    for (int32_t r = 0; r < p->n_rings; r++) {
        const ring *rg = &x->rings[r];
        const lm_queue *q = &rg->q;
        size_t nv = (size_t)(q->nv > 0 ? q->nv : 1);
        put(&b, &rg->L.g, sizeof rg->L.g);
        put_i(&b, rg->L.tpos);
        put_i(&b, rg->L.spike_left);
        put_i(&b, rg->L.bad);
        put_d(&b, rg->L.last);
        put_i(&b, q->nv);
        put_i(&b, q->len);
        for (int64_t e = 0; e < q->len; e++) {
            int64_t j = (q->head + e) % q->cap;
            put_d(&b, q->arr[j]);
            put_i(&b, q->sent[j]);
            put(&b, q->vals + (size_t)j * nv, nv * sizeof(double));
        }
    }
    for (int32_t i = 0; i < p->n_inst; i++) {
        const cx_instance *in = &x->I[i];
        put(&b, in->in_buf, in->n_in * sizeof(double));
        put(&b, in->out_buf, in->n_out * sizeof(double));
        put_i(&b, in->steps);
    }
    return b.n;
}

CX_EXPORT size_t cx_state_size(const cx_exec *x)
{
    return state_write(x, NULL, 0);
}

CX_EXPORT int cx_state_save(const cx_exec *x, void *buf, size_t n)
{
    for (int32_t i = 0; i < x->p->n_inst; i++)
        if (x->I[i].n_rows) return -1;          /* rows the host has not taken */
    if (x->pending || x->op != 0 || x->stage != 0 || n < state_write(x, NULL, 0)) return -1;
    state_write(x, (unsigned char *)buf, n);
    return 0;
}

typedef struct {
    const unsigned char *p;
    size_t n, at;
    int bad;
} rbuf;

static void get(rbuf *b, void *v, size_t n)
{
    if (b->bad || b->at + n > b->n) {
        b->bad = 1;
        return;
    }
    memcpy(v, b->p + b->at, n);
    b->at += n;
}

static int64_t get_i(rbuf *b) { int64_t v = 0; get(b, &v, sizeof v); return v; }
static double get_d(rbuf *b) { double v = 0.0; get(b, &v, sizeof v); return v; }

CX_EXPORT int cx_state_load(cx_exec *x, const void *buf, size_t n)
{
    rbuf b = {(const unsigned char *)buf, n, 0, 0};
    const cx_plan *p = x->p;
    if (get_i(&b) != 0x63786578 || get_i(&b) != CX_ABI_VERSION || get_i(&b) != p->n_inst ||
        get_i(&b) != p->n_rings || b.bad)
        return -1;
    x->seg = (int)get_i(&b);
    x->k = get_i(&b);
    x->pt = (int32_t)get_i(&b);
    x->stepped = (int32_t)get_i(&b);
    x->ended = (int)get_i(&b);
    x->t_reached = get_i(&b);
    x->points = get_i(&b);
    x->last_tick = get_i(&b);
    x->op = x->stage = 0;
    x->pending = 0;
    for (int32_t r = 0; r < p->n_rings && !b.bad; r++) {
        ring *rg = &x->rings[r];
        lm_queue *q = &rg->q;
        int64_t nvq, len;
        size_t nv;
        get(&b, &rg->L.g, sizeof rg->L.g);
        rg->L.tpos = get_i(&b);
        rg->L.spike_left = get_i(&b);
        rg->L.bad = (int)get_i(&b);
        rg->L.last = get_d(&b);
        nvq = get_i(&b);
        len = get_i(&b);
        if (b.bad || nvq != q->nv || len < 0 || (size_t)len > n) return -1;
        nv = (size_t)(nvq > 0 ? nvq : 1);
        lm_queue_free(q);
        if (lm_queue_init(q, (int)nvq, len > 16 ? len : 16)) return -1;
        for (int64_t j = 0; j < len && !b.bad; j++) {
            q->arr[j] = get_d(&b);
            q->sent[j] = get_i(&b);
            get(&b, q->vals + (size_t)j * nv, nv * sizeof(double));
        }
        q->head = 0;
        q->len = len;
    }
    for (int32_t i = 0; i < p->n_inst && !b.bad; i++) {
        cx_instance *in = &x->I[i];
        get(&b, in->in_buf, in->n_in * sizeof(double));
        get(&b, in->out_buf, in->n_out * sizeof(double));
        in->steps = get_i(&b);
        in->n_rows = 0;
    }
    if (b.bad || b.at != n) return -1;
    set_event(x, CX_PAUSED, -1, x->last_tick);
    return 0;
}

CX_EXPORT void cx_free(cx_exec *x)
{
    if (!x) return;
    if (x->rings) {
        for (int32_t k = 0; k < x->p->n_rings; k++)
            lm_queue_free(&x->rings[k].q);
        free(x->rings);
    }
    free(x->stack);
    free(x);
}
