/* quadfmu_core.h -- the framework's FMI-independent part (instances, modes,
 * variable access, logging, error latching, FMU states).  Used by the FMI 2.0
 * glue (quadfmu_fmi2.c) and the FMI 3.0 glue (quadfmu_fmi3.c); models never
 * include it.  Status codes are FMI's (identical in 2.0 and 3.0). */
#ifndef QUADFMU_CORE_H
#define QUADFMU_CORE_H

#include <stddef.h>
#include <stdint.h>
#include "mk_model.h"

enum { QF_OK = 0, QF_WARNING = 1, QF_DISCARD = 2, QF_ERROR = 3, QF_FATAL = 4 };
enum { QF_MODE_INSTANTIATED = 0, QF_MODE_INITIALIZATION = 1, QF_MODE_STEP = 2, QF_MODE_TERMINATED = 3 };

struct QfInstance;
/* the glue's logger: forwards one finished message to the host's callback */
typedef void (*QfLogFn)(const struct QfInstance *inst, int status, const char *category, const char *message);

/* everything an FMU state holds: plain memory, copied as one block;
 * the model's struct MkState follows at QF_DATA_HEADER (aligned) */
typedef struct {
    MkVars v;
    double time;          /* the end of the last step (start time before the first) */
    double start_time;
    int mode;
    int failed;           /* latched: every later step fails */
} QfData;

typedef struct QfInstance {
    char *name;
    QfLogFn log;
    void *host_logger;    /* the host's callback, called by the glue's QfLogFn */
    void *host_env;       /* componentEnvironment / instanceEnvironment */
    int logging_on;       /* debug logging (errors are logged regardless) */
    QfData *d;            /* size qf_data_size() */
    unsigned magic;       /* QF_LIVE while the instance lives, cleared by qf_free (last: the
                           * allocator's own bookkeeping in a freed block overwrites its start) */
} QfInstance;

#define QF_LIVE 0x51464d55u   /* "QFMU": a live instance (QF_MAGIC marks a serialized state) */
/* a live instance of this FMU: not NULL, not freed (a host that frees twice or calls after
 * fmi2FreeInstance / fmi3FreeInstance gets an error status, never a crash, as long as the
 * freed block was not reused) */
MK_INTERNAL int qf_alive(const QfInstance *inst);

MK_INTERNAL size_t qf_data_size(void);
MK_INTERNAL struct MkState *qf_model_state(QfData *d);

/* NULL on failure (message through log if log is not NULL) */
MK_INTERNAL QfInstance *qf_instantiate(const char *name, const char *token, QfLogFn log,
                                       void *host_logger, void *host_env, int logging_on);
MK_INTERNAL void qf_free(QfInstance *inst);
MK_INTERNAL void qf_log(const QfInstance *inst, int status, const char *fmt, ...)
#if defined(__MINGW32__)
    __attribute__((format(gnu_printf, 3, 4)))   /* quadfmu_core.c uses mingw's C99 printf */
#elif defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

MK_INTERNAL int qf_setup_experiment(QfInstance *inst, double start_time);
MK_INTERNAL int qf_enter_initialization(QfInstance *inst);
MK_INTERNAL int qf_exit_initialization(QfInstance *inst);
MK_INTERNAL int qf_do_step(QfInstance *inst, double t, double h);
MK_INTERNAL int qf_terminate(QfInstance *inst);
MK_INTERNAL int qf_reset(QfInstance *inst);

/* typed access by value reference; element types: MK_REAL double, MK_INTEGER,
 * MK_ENUMERATION and MK_INTEGER_OR_ENUMERATION int (32 bit), MK_BOOLEAN int (0 / 1) */
MK_INTERNAL int qf_get(QfInstance *inst, const char *fn, const unsigned int vr[], size_t n, MkType type, void *values);
MK_INTERNAL int qf_set(QfInstance *inst, const char *fn, const unsigned int vr[], size_t n, MkType type, const void *values);

/* FMU states: a malloc'ed copy of the data block */
MK_INTERNAL int qf_get_state(QfInstance *inst, void **state);
MK_INTERNAL int qf_set_state(QfInstance *inst, const void *state);
MK_INTERNAL int qf_free_state(QfInstance *inst, void **state);
MK_INTERNAL size_t qf_serialized_size(void);
MK_INTERNAL int qf_serialize(QfInstance *inst, const void *state, char *out, size_t size);
MK_INTERNAL int qf_deserialize(QfInstance *inst, const char *in, size_t size, void **state);

MK_INTERNAL int qf_unsupported(QfInstance *inst, const char *fn);

#endif
