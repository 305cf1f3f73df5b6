/* mk_model.h -- the model kit's C contract: what a native (C) model defines and what it may
 * call.  It sits below plant/ and controllers/ (which include it) and knows no FMI; the FMU
 * framework (fmus/c/) adapts any model that keeps it.
 *
 * A model is plain C with no FMI in it: one source file beside its Python
 * twin (plant/faults.c beside plant/faults.py, controllers/trajectories.c
 * beside controllers/trajectories.py, ...).  It includes this header and
 * defines exactly these four things:
 *
 *   struct MkState { ... };           the model's internal state: plain memory,
 *                                     no pointers (it is copied by memcpy for
 *                                     FMU states and serialisation)
 *   const size_t mk_state_size = sizeof(struct MkState);
 *   int mk_setup(MkVars *v, struct MkState *s, double t0, MkError *err);
 *   int mk_step(MkVars *v, struct MkState *s, double t, double h, MkError *err);
 *
 * MkVars is generated at build time (mk_variables.h, from the Python adapter's
 * PARAMETERS / INPUTS / OUTPUTS tables): one field per FMU variable, named as
 * the variable, in table order (parameters, inputs, outputs); Real -> double,
 * Integer -> int, Enumeration -> int (the item's value), Boolean -> int (0 / 1).  The model reads parameters and
 * inputs from it and writes its outputs into it.
 *
 * mk_setup: called once at ExitInitializationMode (and again after a Reset and
 *   a new initialisation) with the parameters and inputs as the host set them
 *   and t0 = the experiment's start time.  Validate every parameter, in the
 *   order the Python twin checks them, initialise *s (it is zeroed before the
 *   call) and write the outputs valid at t0.  Return 0, or mk_fail(err, ...)
 *   with a message naming the parameter and its value (the Python twin's
 *   message, e.g. "fault1_efficiency = 1.5: must be in [0, 1]").
 * mk_step: one communication step, called by DoStep(t, h) with h > 0 and t
 *   the end of the previous step (the start time first; the framework checks both).
 *   A discrete model samples its inputs at t and writes the outputs valid at
 *   t (held over [t, t + h)); a continuous model integrates over [t, t + h]
 *   and writes the outputs at t + h.  Return 0 or mk_fail(err, ...).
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
#ifndef MK_MODEL_H
#define MK_MODEL_H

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
#define MK_INTERNAL __attribute__((visibility("hidden")))
#else
#define MK_INTERNAL
#endif

/* a variable's type; MK_INTEGER_OR_ENUMERATION is only an accessor's (fmi2Get/SetInteger reads and
 * writes Integer and Enumeration variables; FMI 3.0: fmi3Get/SetInt32 Integer, fmi3Get/SetInt64
 * Enumeration) */
typedef enum { MK_REAL = 0, MK_INTEGER = 1, MK_BOOLEAN = 2, MK_ENUMERATION = 3, MK_INTEGER_OR_ENUMERATION = 4 } MkType;
typedef enum { MK_PARAMETER = 0, MK_INPUT = 1, MK_OUTPUT = 2 } MkCausality;

/* one row of the generated variable table (index = value reference) */
typedef struct {
    const char *name;
    size_t offset;          /* offsetof(MkVars, name) */
    MkType type;
    MkCausality causality;
} MkVarInfo;

#include "mk_variables.h"   /* generated: MkVars, MK_VR_<name>, MK_N_VARIABLES, ... */

#define MK_ERROR_SIZE 1024
typedef struct { char msg[MK_ERROR_SIZE]; } MkError;

struct MkState;
MK_INTERNAL extern const size_t mk_state_size;
MK_INTERNAL int mk_setup(MkVars *v, struct MkState *s, double t0, MkError *err);
MK_INTERNAL int mk_step(MkVars *v, struct MkState *s, double t, double h, MkError *err);

/* helpers the model kit provides to models (mk_model.c) */
/* printf-like: writes the message into err, returns 1 (so `return mk_fail(...)`) */
MK_INTERNAL int mk_fail(MkError *err, const char *fmt, ...)
#if defined(__MINGW32__)
    __attribute__((format(gnu_printf, 2, 3)))   /* mk_model.c uses mingw's C99 printf */
#elif defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* Python's repr() of a float (shortest round-trip text, "1.0", "inf", "nan") */
MK_INTERNAL const char *mk_repr(double x, char buf[32]);
#define MK_REPR(x) mk_repr((x), (char[32]){0})

/* The C side of modelkit.schema.integer / checked (same messages): return 0, or
 * mk_fail(err, ...) naming the parameter.  mk_check_integer: v in [lo, hi];
 * mk_check_finite: v finite and, with nonneg, v >= 0. */
MK_INTERNAL int mk_check_integer(int v, const char *name, int lo, int hi, MkError *err);
MK_INTERNAL int mk_check_finite(double v, const char *name, int nonneg, MkError *err);

/* A model whose outputs depend on time only (the C side of fmus/quadfmu_slave.py's
 * TimeSignalSlave: Faults, Trajectory): write its outputs at t in a function
 * `static void fn(MkVars *v, const struct MkState *s, double t)`, call it at the end of
 * mk_setup with t0, and let this define mk_step: the outputs at t, held over [t, t + h). */
#define MK_TIME_SIGNAL_STEP(fn)                                                              \
    int mk_step(MkVars *v, struct MkState *s, double t, double h, MkError *err) {           \
        (void)h, (void)err;                                                                  \
        fn(v, s, t);                                                                         \
        return 0;                                                                            \
    }
#endif
