/* quadfmu_model.h -- the contract of a native (C) quadfmu model.
 *
 * A model is plain C with no FMI in it: one source file beside its Python
 * twin (plant/faults.c beside plant/faults.py, controllers/trajectories.c
 * beside controllers/trajectories.py, ...).  It includes this header and
 * defines exactly these four things:
 *
 *   struct QfState { ... };           the model's internal state: plain memory,
 *                                     no pointers (it is copied by memcpy for
 *                                     FMU states and serialisation)
 *   const size_t qf_state_size = sizeof(struct QfState);
 *   int qf_setup(QfVars *v, struct QfState *s, double t0, QfError *err);
 *   int qf_step(QfVars *v, struct QfState *s, double t, double h, QfError *err);
 *
 * QfVars is generated at build time (qf_variables.h, from the Python adapter's
 * PARAMETERS / INPUTS / OUTPUTS tables): one field per FMU variable, named as
 * the variable, in table order (parameters, inputs, outputs); Real -> double,
 * Integer -> int, Enumeration -> int (the item's value), Boolean -> int (0 / 1).  The model reads parameters and
 * inputs from it and writes its outputs into it.
 *
 * qf_setup: called once at ExitInitializationMode (and again after a Reset and
 *   a new initialisation) with the parameters and inputs as the host set them
 *   and t0 = the experiment's start time.  Validate every parameter, in the
 *   order the Python twin checks them, initialise *s (it is zeroed before the
 *   call) and write the outputs valid at t0.  Return 0, or qf_fail(err, ...)
 *   with a message naming the parameter and its value (the Python twin's
 *   message, e.g. "fault1_efficiency = 1.5: must be in [0, 1]").
 * qf_step: one communication step, called by DoStep(t, h) with h > 0 and t
 *   the end of the previous step (the start time first; the framework checks both).
 *   A discrete model samples its inputs at t and writes the outputs valid at
 *   t (held over [t, t + h)); a continuous model integrates over [t, t + h]
 *   and writes the outputs at t + h.  Return 0 or qf_fail(err, ...).
 *
 * Rules: no global or static mutable data (any number of instances live in
 * one process); no I/O, no exit/abort, no allocation (the framework owns the
 * memory); the same operations in the same order as the Python twin, with
 * the libm functions the Python twin's `math` calls (compiled with -O2
 * -ffp-contract=off, never fast-math).  The framework does the rest: FMI 2.0
 * and FMI 3.0 entry points, instances, modes, logging (errors are always
 * logged, whether or not the host turned logging on), error latching (after
 * a failed step every later step fails), FMU state get/set/serialise.
 */
#ifndef QUADFMU_MODEL_H
#define QUADFMU_MODEL_H

#include <stddef.h>

/* No floating-point contraction (fused multiply-add) in any model, also when a foreign host
 * compiles sources/ with its own flags (e.g. fmpy.build: CMake, -std=gnu99, where GCC would
 * contract on FMA platforms): the twins must round like Python, one operation at a time. */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

#if defined(__GNUC__) && !defined(_WIN32)
#define QF_INTERNAL __attribute__((visibility("hidden")))
#else
#define QF_INTERNAL
#endif

/* a variable's type; QF_INTEGER_OR_ENUMERATION is only an accessor's (fmi2Get/SetInteger reads and
 * writes Integer and Enumeration variables; FMI 3.0: fmi3Get/SetInt32 Integer, fmi3Get/SetInt64
 * Enumeration) */
typedef enum { QF_REAL = 0, QF_INTEGER = 1, QF_BOOLEAN = 2, QF_ENUMERATION = 3, QF_INTEGER_OR_ENUMERATION = 4 } QfType;
typedef enum { QF_PARAMETER = 0, QF_INPUT = 1, QF_OUTPUT = 2 } QfCausality;

/* one row of the generated variable table (index = value reference) */
typedef struct {
    const char *name;
    size_t offset;          /* offsetof(QfVars, name) */
    QfType type;
    QfCausality causality;
} QfVarInfo;

#include "qf_variables.h"   /* generated: QfVars, QF_VR_<name>, QF_N_VARIABLES, ... */

#define QF_ERROR_SIZE 1024
typedef struct { char msg[QF_ERROR_SIZE]; } QfError;

struct QfState;
QF_INTERNAL extern const size_t qf_state_size;
QF_INTERNAL int qf_setup(QfVars *v, struct QfState *s, double t0, QfError *err);
QF_INTERNAL int qf_step(QfVars *v, struct QfState *s, double t, double h, QfError *err);

/* helpers the framework provides to models */
/* printf-like: writes the message into err, returns 1 (so `return qf_fail(...)`) */
QF_INTERNAL int qf_fail(QfError *err, const char *fmt, ...)
#if defined(__MINGW32__)
    __attribute__((format(gnu_printf, 2, 3)))   /* quadfmu_core.c uses mingw's C99 printf */
#elif defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* Python's repr() of a float (shortest round-trip text, "1.0", "inf", "nan") */
QF_INTERNAL const char *qf_repr(double x, char buf[32]);
#define QF_REPR(x) qf_repr((x), (char[32]){0})

/* The C side of plant.parameters.integer / checked (same messages): return 0, or
 * qf_fail(err, ...) naming the parameter.  qf_check_integer: v in [lo, hi];
 * qf_check_finite: v finite and, with nonneg, v >= 0. */
QF_INTERNAL int qf_check_integer(int v, const char *name, int lo, int hi, QfError *err);
QF_INTERNAL int qf_check_finite(double v, const char *name, int nonneg, QfError *err);

/* A model whose outputs depend on time only (the C side of fmus/quadfmu_slave.py's
 * TimeSignalSlave: Faults, Trajectory): write its outputs at t in a function
 * `static void fn(QfVars *v, const struct QfState *s, double t)`, call it at the end of
 * qf_setup with t0, and let this define qf_step: the outputs at t, held over [t, t + h). */
#define QF_TIME_SIGNAL_STEP(fn)                                                              \
    int qf_step(QfVars *v, struct QfState *s, double t, double h, QfError *err) {           \
        (void)h, (void)err;                                                                  \
        fn(v, s, t);                                                                         \
        return 0;                                                                            \
    }
#endif
