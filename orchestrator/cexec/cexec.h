/* cexec.h: the C executor of the orchestrator's schedule (generic: knows no model).

   Pure C99 and the FMI 2.0 / 3.0 headers (fmpy/c-code or the standard's); no Python.h.
   The same sources build the executor library the orchestrator loads with ctypes
   (orchestrator/cexec/__init__.py compiles every .c of this folder on first use) and any
   other host that links them (a container FMU: dlopen/dlsym the inner FMUs, fill the tables).

   A run, as the orchestrator's reference loop (orchestrator/loop.py) makes it, is a list of
   communication points on integer ticks (time = tick / base).  The planner
   (orchestrator/cexec/planner.py) writes it as a head (points with absolute ticks), a cycle
   (points with ticks relative to the cycle's start, repeated `cycles` times from tick T, every
   L ticks) and a tail (absolute ticks); every point is a list of ops in the algorithm's
   order.  The executor runs them against the instances, exactly as the reference loop does:

     CX_OP_COPY   in_buf[a] of inst = out_buf[c] of instance b          (zero-delay link)
     CX_OP_RING   in_buf[a] of inst = the value ring b holds at tick       (delay / link model)
     CX_OP_AGE    in_buf[a] of inst = (tick - the send tick of that value) / base   (age_to)
     CX_OP_STEP   inst steps from tick with step size h (a double the planner computed in
                  the host's arithmetic); its outputs are valid at tv = tick + a:
                    FMI 2.0: fmi2SetReal (n_in > 0), fmi2DoStep(c, tick/base, h, fmi2True),
                             fmi2GetReal;
                    FMI 3.0: fmi3SetFloat64 (n_in > 0), fmi3DoStep(..., fmi3True, &event,
                             &terminate, &early, &last) (terminate -> CX_TERMINATE),
                             fmi3GetFloat64;
                  any status > Warning stops at once (CX_FAILED); then steps += 1; the
                  non-finite check (s = 0.0 + out[0] + ... + out[n_out-1]; s - s != 0.0 or
                  |s| > 1e300 -> CX_NONFINITE: the host's own check decides); publications
                  into rings (linkmodel.h lm_link_push: arrival or loss, the ordering rule); the
                  row (tv / base, out_buf[0 .. n_rec)) into
                  the instance's row buffer; its stop conditions in order (tv >= after and the
                  expression true -> CX_STOP; an expression C cannot decide -> CX_DEFER).
     a point then sets t_reached = max(t_reached, tick + reach) when it stepped anything.

   Status / error reporting: cx_run returns a CX_* code and fills cx_event (the instance's
   index and name, the FMI call's name, its status, the tick, the step size ...).  After
   CX_NONFINITE or CX_DEFER the host decides and calls cx_accept(x, value) (or ends the run);
   the next cx_run continues the interrupted step where it stopped.  Nothing here aborts,
   prints or exits.  */
#ifndef CEXEC_H
#define CEXEC_H

#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"
#include "linkmodel.h"

#define CX_ABI_VERSION 4

#ifdef _WIN32
#define CX_EXPORT __declspec(dllexport)
#else
#define CX_EXPORT __attribute__((visibility("default")))
#endif

/* ---- what cx_run returns (cx_event.result) -------------------------------------------- */
enum {
    CX_DONE = 0,        /* every point of the plan ran (the run reached stop)                */
    CX_PAUSED = 1,      /* until_tick or max_points reached: call cx_run again               */
    CX_ROWS_FULL = 2,   /* an instance's row buffer is full: take its rows (set n_rows = 0),
                           call cx_run again (nothing of the pending step has been done)     */
    CX_FAILED = 3,      /* an FMI call returned > Warning: event.inst, call, status, tick, h */
    CX_NONFINITE = 4,   /* the outputs' check flagged (event.inst, tick, tv, status = the
                           worst status of the step): the host checks; cx_accept(x, 1) goes on */
    CX_STOP = 5,        /* stop condition event.cond is true at tv                            */
    CX_DEFER = 6,       /* stop condition event.cond: an operation C does not decide (a Python
                           error case: division by zero, a domain error, an overflow); the
                           host evaluates it; cx_accept(x, truth) goes on (truth 0) or the host
                           ends the run                                                     */
    CX_TERMINATE = 7,   /* FMI 3.0 terminateSimulation after the step: event.t_end (the
                           lastSuccessfulTime of an early return, else tick/base + h)        */
    CX_ERROR = -1       /* misuse (a bad plan, cx_run after an ending): event.message          */
};

/* ---- the instances (the host fills these; the executor never frees them) -------------- */
typedef struct {
    /* FMI 2.0 */
    fmi2SetRealTYPE *fmi2SetReal;
    fmi2DoStepTYPE *fmi2DoStep;
    fmi2GetRealTYPE *fmi2GetReal;
    /* FMI 3.0 */
    fmi3SetFloat64TYPE *fmi3SetFloat64;
    fmi3DoStepTYPE *fmi3DoStep;
    fmi3GetFloat64TYPE *fmi3GetFloat64;
} cx_functions;

typedef struct {
    const char *name;              /* for messages                                           */
    int32_t fmi;                   /* 2 or 3                                                 */
    int32_t pad0;
    void *component;               /* fmi2Component / fmi3Instance                           */
    cx_functions f;                /* the three functions of its FMI version                 */
    size_t n_in, n_out;
    const uint32_t *in_vr;         /* n_in value references (fmi2/fmi3ValueReference)        */
    const uint32_t *out_vr;        /* n_out                                                  */
    double *in_buf;                /* n_in: the values set before each step                  */
    double *out_buf;               /* n_out: the outputs after each step (the host reads them) */
    /* recording: rows of 1 + n_rec doubles (time first), the first n_rec outputs */
    size_t n_rec;
    double *rows;                  /* NULL: not recorded                                     */
    size_t row_cap;                /* rows the buffer holds                                  */
    size_t n_rows;                 /* rows written since the host last took them             */
    int64_t steps;                 /* successful steps (the host sets the start value)       */
    /* what follows a step (indices into cx_plan.pubs / cx_plan.cond_list) */
    int32_t first_pub, n_pub;
    int32_t first_cond, n_cond;
} cx_instance;

/* ---- the plan (plain data: the orchestrator builds it with ctypes; a container may embed
        it as C initialisers) ----------------------------------------------------------- */
enum { CX_OP_COPY = 1, CX_OP_RING = 2, CX_OP_STEP = 3, CX_OP_AGE = 4 };

typedef struct {
    int32_t kind;                  /* CX_OP_*                                                */
    int32_t inst;                  /* the instance read into / stepped                       */
    int64_t a, b, c;               /* COPY: a = input index, b = source instance, c = output index;
                                      RING, AGE: a = input index, b = ring;  STEP: a = tv - tick */
    double h;                      /* STEP: the step size                                    */
} cx_op;

typedef struct {
    int64_t tick;                  /* absolute (head, tail) or offset from the cycle's start  */
    int32_t first_op, n_ops;       /* into cx_plan.ops                                       */
    int64_t reach;                 /* t_reached = max(t_reached, tick + reach) (if any step)  */
    int32_t steps;                 /* 0: the point steps nothing (reach unused)              */
    int32_t pad0;
} cx_point;

typedef struct {
    int32_t ring, out;             /* publish out_buf[out] into ring                         */
} cx_pub;

typedef struct {                   /* one connection's history: linkmodel.h's link and queue */
    lm_params p;                   /* the link model (p.random 0, no jitter: a fixed delay)  */
    lm_pcg64 g;                    /* its generator's state now (lm_link_resume)             */
    int64_t tpos, spike_left;      /* the model's state now                                  */
    int32_t bad, pad0;
    double last;                   /* the fifo rule's previous arrival                       */
} cx_ring_plan;

/* Stop expressions: a stack machine over doubles, Python's semantics (truth: != 0.0, so NaN
   is true; `and` / `or` give an operand; comparisons 1.0 / 0.0).  Operands pushed left to
   right; a jump's target is an index into the condition's own ops. */
enum {
    CX_E_CONST = 1,   /* push value                                                          */
    CX_E_VAR,         /* push out_buf[idx] of instance inst                                  */
    CX_E_NEG, CX_E_NOT,
    CX_E_ADD, CX_E_SUB, CX_E_MUL, CX_E_DIV, CX_E_MOD, CX_E_FLOORDIV, CX_E_POW,
    CX_E_LT, CX_E_LE, CX_E_GT, CX_E_GE, CX_E_EQ, CX_E_NE,
    CX_E_ABS, CX_E_SQRT, CX_E_SIN, CX_E_COS, CX_E_TAN, CX_E_ASIN, CX_E_ACOS, CX_E_ATAN,
    CX_E_EXP, CX_E_LOG, CX_E_LOG10, CX_E_FLOOR, CX_E_CEIL, CX_E_DEGREES, CX_E_RADIANS,
    CX_E_ISFINITE, CX_E_ISNAN, CX_E_ATAN2,
    CX_E_MIN, CX_E_MAX,               /* idx: the number of arguments (>= 2)                 */
    CX_E_JUMP_IF_FALSE_OR_POP,        /* `and`: top false -> jump to idx keeping it, else pop */
    CX_E_JUMP_IF_TRUE_OR_POP,         /* `or`                                                 */
    CX_E_POP_JUMP_IF_FALSE,           /* `x if c else y`: pop c; false -> jump to idx         */
    CX_E_JUMP                         /* jump to idx                                          */
};

typedef struct {
    int32_t op, inst, idx, pad0;
    double value;
} cx_expr_op;

typedef struct {
    int64_t after;                 /* evaluated from this tick on                            */
    int32_t first, n;              /* its ops in cx_plan.expr                                */
} cx_cond;

typedef struct {
    int32_t abi;                   /* CX_ABI_VERSION                                         */
    int32_t n_inst;
    int64_t base;                  /* ticks per second (every tick and base < 2^53)          */
    int64_t start, stop;           /* ticks                                                  */
    const cx_point *head; int32_t n_head, pad0;
    const cx_point *cycle; int32_t n_cycle, pad1;
    int64_t T, L, cycles;          /* the cycle's points at T + k L + offset, k < cycles      */
    const cx_point *tail; int32_t n_tail, pad2;
    const cx_op *ops; int32_t n_ops, pad3;
    const cx_pub *pubs; int32_t n_pubs, pad4;
    const cx_ring_plan *rings; int32_t n_rings, pad5;
    const cx_cond *conds; int32_t n_conds, pad6;
    const int32_t *cond_list; int32_t n_cond_list, pad7;   /* per instance: its conditions   */
    const cx_expr_op *expr; int32_t n_expr, pad8;
} cx_plan;

typedef struct {
    int32_t result;                /* the CX_* code of the last cx_run                        */
    int32_t inst;                  /* the instance concerned, or -1                           */
    const char *name;              /* its name (cx_instance.name)                             */
    const char *call;              /* "fmi2DoStep", ... (CX_FAILED)                           */
    int32_t status;                /* the FMI status (CX_FAILED; CX_NONFINITE: the worst)     */
    int32_t cond;                  /* CX_STOP, CX_DEFER: the condition's index               */
    int64_t tick;                  /* the point's tick                                        */
    int64_t tv;                    /* the outputs' tick (CX_NONFINITE, CX_STOP, CX_DEFER)     */
    double h;                      /* the step size of that step                              */
    double t_end;                  /* CX_TERMINATE                                            */
    char message[256];             /* CX_ERROR                                                */
} cx_event;

typedef struct cx_exec cx_exec;    /* opaque: the position in the plan, the rings, the event */

/* A new executor of `plan` over `insts` (both must outlive it; the executor reads the plan
   and writes in_buf, out_buf, rows, n_rows, steps of the instances).  NULL on a bad plan or
   no memory: `err` (errlen bytes) says why. */
CX_EXPORT cx_exec *cx_new(const cx_plan *plan, cx_instance *insts, char *err, size_t errlen);

/* The history before the first point: push (arrival, send tick, value) into ring r, in
   arrival order (the orchestrator pushes (-inf, start, the producer's output after
   initialization): the held value). 0 or -1. */
CX_EXPORT int cx_ring_push(cx_exec *x, int32_t ring, double arrival, int64_t sent, double value);

/* Run the points with tick < until_tick, at most max_points of them (<= 0: no limit), from
   where the last call stopped; the CX_* code (cx_event for the details). */
CX_EXPORT int cx_run(cx_exec *x, int64_t until_tick, int64_t max_points);

/* After CX_NONFINITE (value 1: the host's check passed) or CX_DEFER (value: the condition's
   truth, 0 to go on): the next cx_run continues the step.  0, or -1 if nothing is pending. */
CX_EXPORT int cx_accept(cx_exec *x, int value);

/* Evaluate stop condition `cond` on the instances' current outputs (its `after` ignored): 1
   true, 0 false, -1 an operation the host decides (CX_DEFER's cases), -2 no such condition. */
CX_EXPORT int cx_condition(cx_exec *x, int32_t cond);

CX_EXPORT const cx_event *cx_last_event(const cx_exec *x);
CX_EXPORT int64_t cx_next_tick(const cx_exec *x);     /* the next point's tick, stop at the end */
CX_EXPORT int64_t cx_t_reached(const cx_exec *x);     /* the latest outputs' tick             */
CX_EXPORT int64_t cx_points(const cx_exec *x);        /* points completed                     */
CX_EXPORT int64_t cx_last_tick(const cx_exec *x);     /* the last completed point's tick (start
                                                         before the first)                    */
/* The executor's state between two points (after CX_PAUSED or CX_DONE, every row taken: n_rows 0),
   for a host's FMU state: its position in the plan, counts, the links' queues and generator
   and model states, the instances' in/out buffers and steps (not the FMUs: the host saves those).
   cx_state_size: the bytes cx_state_save writes; cx_state_save: 0, or -1 (inside a point, an
   event pending, rows not taken, n too small); cx_state_load: a saved state into an executor
   of the same plan and instances (0, or -1: another plan, a truncated buffer). */
CX_EXPORT size_t cx_state_size(const cx_exec *x);
CX_EXPORT int cx_state_save(const cx_exec *x, void *buf, size_t n);
CX_EXPORT int cx_state_load(cx_exec *x, const void *buf, size_t n);

CX_EXPORT void cx_free(cx_exec *x);
CX_EXPORT int cx_abi_version(void);

#endif
