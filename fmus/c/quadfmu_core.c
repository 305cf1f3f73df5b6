/* quadfmu_core.c -- the framework's FMI-independent part (see quadfmu_core.h).
 * No global mutable state: everything lives in the instance. */
#if defined(__MINGW32__) && !defined(__USE_MINGW_ANSI_STDIO)
#define __USE_MINGW_ANSI_STDIO 1   /* Windows: C99's vsnprintf (the messages), not msvcrt's */
#endif
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "quadfmu_core.h"

#define QF_ROW(name, type, causality, start) {#name, offsetof(MkVars, name), type, causality},
static const MkVarInfo qf_info[MK_N_VARIABLES] = {MK_VARIABLES(QF_ROW)};
#undef QF_ROW

#define QF_ALIGN 16
#define QF_DATA_HEADER ((sizeof(QfData) + QF_ALIGN - 1) / QF_ALIGN * QF_ALIGN)
/* serialised state: magic, size, the instantiation token's hash, then the data block */
#define QF_MAGIC 0x31534d4655464451ull   /* "QDFUMS1" */
#define QF_SER_HEADER (3 * sizeof(uint64_t))

static const char *const MODE_NAMES[] = {"Instantiated", "Initialization Mode", "Step Mode", "Terminated"};

size_t qf_data_size(void) { return QF_DATA_HEADER + mk_state_size; }

struct MkState *qf_model_state(QfData *d) { return (struct MkState *)((char *)d + QF_DATA_HEADER); }

/* ---- logging --------------------------------------------------------------- */
static const char *category_of(int status) {
    switch (status) {
    case QF_OK: return "logAll";
    case QF_WARNING: return "logStatusWarning";
    case QF_DISCARD: return "logStatusDiscard";
    case QF_ERROR: return "logStatusError";
    default: return "logStatusFatal";
    }
}

void qf_log(const QfInstance *inst, int status, const char *fmt, ...) {
    char msg[2 * MK_ERROR_SIZE];
    if (inst == NULL || inst->log == NULL) return;
    if (status == QF_OK && !inst->logging_on) return;   /* errors and warnings: always */
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    inst->log(inst, status, category_of(status), msg);
}

/* ---- instances ------------------------------------------------------------- */
static void set_starts(MkVars *v) {
#define QF_START(name, type, causality, start) v->name = start;
    MK_VARIABLES(QF_START)
#undef QF_START
}

static void clear(QfInstance *inst) {
    memset(inst->d, 0, qf_data_size());
    set_starts(&inst->d->v);
    inst->d->mode = QF_MODE_INSTANTIATED;
}

QfInstance *qf_instantiate(const char *name, const char *token, QfLogFn log, void *host_logger,
                           void *host_env, int logging_on) {
    QfInstance probe = {(char *)(name ? name : "?"), log, host_logger, host_env, logging_on, NULL, 0};
    if (name == NULL || name[0] == '\0') {
        qf_log(&probe, QF_ERROR, "%s: instantiate: the instance name is missing", MK_MODEL_IDENTIFIER);
        return NULL;
    }
    if (token == NULL || strcmp(token, MK_INSTANTIATION_TOKEN) != 0) {
        qf_log(&probe, QF_ERROR, "%s: instantiate: wrong GUID / instantiation token %s%s%s (this FMU's is %s):"
               " the modelDescription.xml does not belong to this binary", name, token ? "\"" : "",
               token ? token : "NULL", token ? "\"" : "", MK_INSTANTIATION_TOKEN);
        return NULL;
    }
    QfInstance *inst = calloc(1, sizeof *inst);
    char *copy = malloc(strlen(name) + 1);
    QfData *d = calloc(1, qf_data_size());
    if (inst == NULL || copy == NULL || d == NULL) {
        free(inst), free(copy), free(d);
        qf_log(&probe, QF_ERROR, "%s: instantiate: out of memory", name);
        return NULL;
    }
    strcpy(copy, name);
    *inst = probe;
    inst->name = copy;
    inst->d = d;
    inst->magic = QF_LIVE;
    clear(inst);
    return inst;
}

int qf_alive(const QfInstance *inst) {
    return inst != NULL && inst->magic == QF_LIVE;
}

void qf_free(QfInstance *inst) {
    if (!qf_alive(inst)) return;   /* NULL, or freed already: nothing to free twice */
    *(volatile unsigned *)&inst->magic = 0;   /* volatile: a store before free() is otherwise dropped */
    free(inst->d);
    free(inst->name);
    free(inst);
}

static int bad_mode(QfInstance *inst, const char *fn) {
    qf_log(inst, QF_ERROR, "%s: %s is not allowed in %s", inst->name, fn, MODE_NAMES[inst->d->mode]);
    return QF_ERROR;
}

int qf_setup_experiment(QfInstance *inst, double start_time) {
    if (inst->d->mode != QF_MODE_INSTANTIATED) return bad_mode(inst, "setting up the experiment");
    if (!isfinite(start_time)) {
        qf_log(inst, QF_ERROR, "%s: start time = %s: must be finite", inst->name, MK_REPR(start_time));
        return QF_ERROR;
    }
    inst->d->start_time = start_time;
    inst->d->time = start_time;
    return QF_OK;
}

int qf_enter_initialization(QfInstance *inst) {
    if (inst->d->mode != QF_MODE_INSTANTIATED) return bad_mode(inst, "EnterInitializationMode");
    inst->d->mode = QF_MODE_INITIALIZATION;
    return QF_OK;
}

int qf_exit_initialization(QfInstance *inst) {
    QfData *d = inst->d;
    MkError err = {{0}};
    if (d->mode != QF_MODE_INITIALIZATION) return bad_mode(inst, "ExitInitializationMode");
    memset(qf_model_state(d), 0, mk_state_size);
    d->mode = QF_MODE_STEP;
    d->time = d->start_time;
    if (mk_setup(&d->v, qf_model_state(d), d->start_time, &err) != 0) {
        d->failed = 1;
        qf_log(inst, QF_ERROR, "%s: bad parameter: %s", inst->name, err.msg);
        return QF_ERROR;
    }
    return QF_OK;
}

int qf_do_step(QfInstance *inst, double t, double h) {
    QfData *d = inst->d;
    MkError err = {{0}};
    if (d->mode != QF_MODE_STEP) return bad_mode(inst, "DoStep");
    if (d->failed) {
        qf_log(inst, QF_ERROR, "%s: instance failed earlier; terminate it", inst->name);
        return QF_ERROR;
    }
    if (!(h > 0.0) || !isfinite(h)) {
        qf_log(inst, QF_ERROR, "%s: DoStep at t = %s s: communication step size h = %s: must be > 0 and finite",
               inst->name, MK_REPR(t), MK_REPR(h));
        return QF_ERROR;
    }
    /* t must be the start time, then the previous point plus its step size (tolerance 1e-9 of
     * the time, at most 1e-6 of the step: the same rule as the pythonfmu flavour's wrapper) */
    if (!isfinite(t) || fabs(t - d->time) > fmin(1e-9 * fmax(1.0, fabs(d->time)), 1e-6 * h)) {
        qf_log(inst, QF_ERROR, "%s: DoStep: communication point t = %s s %s: expected %s s (the start time,"
               " then the previous communication point plus its step size)", inst->name, MK_REPR(t),
               t < d->time ? "goes backwards" : (isfinite(t) ? "jumps ahead" : "is not finite"), MK_REPR(d->time));
        return QF_ERROR;
    }
    if (mk_step(&d->v, qf_model_state(d), t, h, &err) != 0) {
        d->failed = 1;
        qf_log(inst, QF_ERROR, "%s: doStep failed at t = %s s: %s", inst->name, MK_REPR(t), err.msg);
        return QF_ERROR;
    }
    d->time = t + h;
    return QF_OK;
}

int qf_terminate(QfInstance *inst) {
    if (inst->d->mode != QF_MODE_STEP) return bad_mode(inst, "Terminate");
    inst->d->mode = QF_MODE_TERMINATED;
    return QF_OK;
}

int qf_reset(QfInstance *inst) {
    clear(inst);
    return QF_OK;
}

/* ---- variables ------------------------------------------------------------- */
static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean", "Enumeration", "Integer or Enumeration"};

static int check_vr(QfInstance *inst, const char *fn, unsigned int vr, MkType type) {
    if (vr >= MK_N_VARIABLES) {
        qf_log(inst, QF_ERROR, "%s: %s: unknown value reference %u (this FMU has 0..%d)", inst->name, fn, vr,
               MK_N_VARIABLES - 1);
        return 0;
    }
    MkType have = qf_info[vr].type;
    if (have != type && !(type == MK_INTEGER_OR_ENUMERATION && (have == MK_INTEGER || have == MK_ENUMERATION))) {
        qf_log(inst, QF_ERROR, "%s: %s: variable %s (value reference %u) is %s, not %s", inst->name, fn,
               qf_info[vr].name, vr, TYPE_NAMES[qf_info[vr].type], TYPE_NAMES[type]);
        return 0;
    }
    return 1;
}

int qf_get(QfInstance *inst, const char *fn, const unsigned int vr[], size_t n, MkType type, void *values) {
    if (n > 0 && (vr == NULL || values == NULL)) return QF_ERROR;
    for (size_t k = 0; k < n; k++) {
        if (!check_vr(inst, fn, vr[k], type)) return QF_ERROR;
        const char *src = (const char *)&inst->d->v + qf_info[vr[k]].offset;
        if (type == MK_REAL) memcpy((double *)values + k, src, sizeof(double));
        else memcpy((int *)values + k, src, sizeof(int));
    }
    return QF_OK;
}

int qf_set(QfInstance *inst, const char *fn, const unsigned int vr[], size_t n, MkType type, const void *values) {
    int mode = inst->d->mode;
    if (n > 0 && (vr == NULL || values == NULL)) return QF_ERROR;
    for (size_t k = 0; k < n; k++) {
        if (!check_vr(inst, fn, vr[k], type)) return QF_ERROR;
        const MkVarInfo *info = &qf_info[vr[k]];
        if (info->causality == MK_OUTPUT) {
            qf_log(inst, QF_ERROR, "%s: %s: %s is an output and cannot be set", inst->name, fn, info->name);
            return QF_ERROR;
        }
        if (info->causality == MK_PARAMETER && mode != QF_MODE_INSTANTIATED && mode != QF_MODE_INITIALIZATION) {
            qf_log(inst, QF_ERROR, "%s: %s: parameter %s (variability fixed) can be set only before"
                   " ExitInitializationMode", inst->name, fn, info->name);
            return QF_ERROR;
        }
        if (mode == QF_MODE_TERMINATED) return bad_mode(inst, fn);
        char *dst = (char *)&inst->d->v + info->offset;
        if (type == MK_REAL) memcpy(dst, (const double *)values + k, sizeof(double));
        else if (type == MK_BOOLEAN) { int b = ((const int *)values)[k] != 0; memcpy(dst, &b, sizeof b); }
        else memcpy(dst, (const int *)values + k, sizeof(int));
    }
    return QF_OK;
}

/* ---- FMU states ------------------------------------------------------------ */
int qf_get_state(QfInstance *inst, void **state) {
    if (state == NULL) return QF_ERROR;
    if (*state == NULL) *state = malloc(qf_data_size());
    if (*state == NULL) {
        qf_log(inst, QF_ERROR, "%s: GetFMUstate: out of memory", inst->name);
        return QF_ERROR;
    }
    memcpy(*state, inst->d, qf_data_size());
    return QF_OK;
}

int qf_set_state(QfInstance *inst, const void *state) {
    if (state == NULL) {
        qf_log(inst, QF_ERROR, "%s: SetFMUstate: the state is NULL", inst->name);
        return QF_ERROR;
    }
    memcpy(inst->d, state, qf_data_size());
    return QF_OK;
}

int qf_free_state(QfInstance *inst, void **state) {
    (void)inst;
    if (state != NULL) {
        free(*state);
        *state = NULL;
    }
    return QF_OK;
}

size_t qf_serialized_size(void) { return QF_SER_HEADER + qf_data_size(); }

static uint64_t token_hash(void) {   /* FNV-1a of the instantiation token */
    uint64_t h = 1469598103934665603ull;
    for (const char *c = MK_INSTANTIATION_TOKEN; *c; c++) h = (h ^ (unsigned char)*c) * 1099511628211ull;
    return h;
}

int qf_serialize(QfInstance *inst, const void *state, char *out, size_t size) {
    uint64_t head[3] = {QF_MAGIC, (uint64_t)qf_data_size(), token_hash()};
    if (state == NULL || out == NULL || size < qf_serialized_size()) {
        qf_log(inst, QF_ERROR, "%s: SerializeFMUstate: needs a state and a buffer of %zu bytes (got %zu)",
               inst->name, qf_serialized_size(), size);
        return QF_ERROR;
    }
    memcpy(out, head, sizeof head);
    memcpy(out + QF_SER_HEADER, state, qf_data_size());
    return QF_OK;
}

int qf_deserialize(QfInstance *inst, const char *in, size_t size, void **state) {
    uint64_t head[3];
    if (in == NULL || state == NULL || size != qf_serialized_size()) {
        qf_log(inst, QF_ERROR, "%s: DeSerializeFMUstate: expected %zu bytes, got %zu", inst->name,
               qf_serialized_size(), size);
        return QF_ERROR;
    }
    memcpy(head, in, sizeof head);
    if (head[0] != QF_MAGIC || head[1] != qf_data_size() || head[2] != token_hash()) {
        qf_log(inst, QF_ERROR, "%s: DeSerializeFMUstate: not a serialised state of this FMU (%s)", inst->name,
               MK_MODEL_IDENTIFIER);
        return QF_ERROR;
    }
    if (*state == NULL) *state = malloc(qf_data_size());
    if (*state == NULL) return QF_ERROR;
    memcpy(*state, in + QF_SER_HEADER, qf_data_size());
    return QF_OK;
}

int qf_unsupported(QfInstance *inst, const char *fn) {
    qf_log(inst, QF_ERROR, "%s: %s is not supported by this co-simulation FMU", inst ? inst->name : "?", fn);
    return QF_ERROR;
}
