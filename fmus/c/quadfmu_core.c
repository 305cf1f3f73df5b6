/* quadfmu_core.c -- the framework's FMI-independent part (see quadfmu_core.h).
 * No global mutable state: everything lives in the instance. */
#if defined(__MINGW32__) && !defined(__USE_MINGW_ANSI_STDIO)
#define __USE_MINGW_ANSI_STDIO 1   /* Windows: C99's vsnprintf and strtod (messages, qf_repr), not msvcrt's */
#endif
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "quadfmu_core.h"

#define QF_ROW(name, type, causality, start) {#name, offsetof(QfVars, name), type, causality},
static const QfVarInfo qf_info[QF_N_VARIABLES] = {QF_VARIABLES(QF_ROW)};
#undef QF_ROW

#define QF_ALIGN 16
#define QF_DATA_HEADER ((sizeof(QfData) + QF_ALIGN - 1) / QF_ALIGN * QF_ALIGN)
/* serialised state: magic, size, the instantiation token's hash, then the data block */
#define QF_MAGIC 0x31534d4655464451ull   /* "QDFUMS1" */
#define QF_SER_HEADER (3 * sizeof(uint64_t))

static const char *const MODE_NAMES[] = {"Instantiated", "Initialization Mode", "Step Mode", "Terminated"};

size_t qf_data_size(void) { return QF_DATA_HEADER + qf_state_size; }

struct QfState *qf_model_state(QfData *d) { return (struct QfState *)((char *)d + QF_DATA_HEADER); }

/* ---- helpers for models -------------------------------------------------- */
int qf_fail(QfError *err, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->msg, sizeof err->msg, fmt, ap);
    va_end(ap);
    return 1;
}

int qf_check_integer(int v, const char *name, int lo, int hi, QfError *err) {
    if (!(lo <= v && v <= hi)) return qf_fail(err, "%s = %d: must be an integer in [%d, %d]", name, v, lo, hi);
    return 0;
}

int qf_check_finite(double v, const char *name, int nonneg, QfError *err) {
    if (!isfinite(v) || (nonneg && v < 0.0))
        return qf_fail(err, "%s = %s: must be %s", name, QF_REPR(v), nonneg ? ">= 0" : "finite");
    return 0;
}

const char *qf_repr(double x, char buf[32]) {
    char tmp[40], digits[24];
    int nd = 0, exp;
    if (isnan(x)) return strcpy(buf, "nan");
    if (isinf(x)) return strcpy(buf, x > 0 ? "inf" : "-inf");
    for (int p = 0; p <= 17; p++) {   /* the shortest digits that round-trip, as Python's repr */
        snprintf(tmp, sizeof tmp, "%.*e", p, x);
        if (strtod(tmp, NULL) == x) break;
    }
    const char *c = tmp + (tmp[0] == '-');
    for (; *c && *c != 'e'; c++)
        if (*c >= '0' && *c <= '9') digits[nd++] = *c;
    exp = atoi(c + 1);
    while (nd > 1 && digits[nd - 1] == '0') nd--;
    char *o = buf;
    if (tmp[0] == '-') *o++ = '-';
    if (exp >= -4 && exp < 16) {   /* Python: fixed notation for 1e-4 <= |x| < 1e16 */
        if (exp < 0) {
            *o++ = '0', *o++ = '.';
            for (int k = 0; k < -exp - 1; k++) *o++ = '0';
            for (int k = 0; k < nd; k++) *o++ = digits[k];
        } else {
            for (int k = 0; k <= exp; k++) *o++ = k < nd ? digits[k] : '0';
            *o++ = '.';
            if (nd > exp + 1) for (int k = exp + 1; k < nd; k++) *o++ = digits[k];
            else *o++ = '0';
        }
        *o = '\0';
    } else {
        *o++ = digits[0];
        if (nd > 1) {
            *o++ = '.';
            for (int k = 1; k < nd; k++) *o++ = digits[k];
        }
        snprintf(o, 8, "e%c%02d", exp < 0 ? '-' : '+', (exp < 0 ? -exp : exp) % 1000);   /* |exp| <= 324 */
    }
    return buf;
}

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
    char msg[2 * QF_ERROR_SIZE];
    if (inst == NULL || inst->log == NULL) return;
    if (status == QF_OK && !inst->logging_on) return;   /* errors and warnings: always */
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    inst->log(inst, status, category_of(status), msg);
}

/* ---- instances ------------------------------------------------------------- */
static void set_starts(QfVars *v) {
#define QF_START(name, type, causality, start) v->name = start;
    QF_VARIABLES(QF_START)
#undef QF_START
}

static void clear(QfInstance *inst) {
    memset(inst->d, 0, qf_data_size());
    set_starts(&inst->d->v);
    inst->d->mode = QF_MODE_INSTANTIATED;
}

QfInstance *qf_instantiate(const char *name, const char *token, QfLogFn log, void *host_logger,
                           void *host_env, int logging_on) {
    QfInstance probe = {(char *)(name ? name : "?"), log, host_logger, host_env, logging_on, NULL};
    if (name == NULL || name[0] == '\0') {
        qf_log(&probe, QF_ERROR, "%s: instantiate: the instance name is missing", QF_MODEL_IDENTIFIER);
        return NULL;
    }
    if (token == NULL || strcmp(token, QF_INSTANTIATION_TOKEN) != 0) {
        qf_log(&probe, QF_ERROR, "%s: instantiate: wrong GUID / instantiation token %s%s%s (this FMU's is %s):"
               " the modelDescription.xml does not belong to this binary", name, token ? "\"" : "",
               token ? token : "NULL", token ? "\"" : "", QF_INSTANTIATION_TOKEN);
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
    clear(inst);
    return inst;
}

void qf_free(QfInstance *inst) {
    if (inst == NULL) return;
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
        qf_log(inst, QF_ERROR, "%s: start time = %s: must be finite", inst->name, QF_REPR(start_time));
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
    QfError err = {{0}};
    if (d->mode != QF_MODE_INITIALIZATION) return bad_mode(inst, "ExitInitializationMode");
    memset(qf_model_state(d), 0, qf_state_size);
    d->mode = QF_MODE_STEP;
    d->time = d->start_time;
    if (qf_setup(&d->v, qf_model_state(d), d->start_time, &err) != 0) {
        d->failed = 1;
        qf_log(inst, QF_ERROR, "%s: bad parameter: %s", inst->name, err.msg);
        return QF_ERROR;
    }
    return QF_OK;
}

int qf_do_step(QfInstance *inst, double t, double h) {
    QfData *d = inst->d;
    QfError err = {{0}};
    if (d->mode != QF_MODE_STEP) return bad_mode(inst, "DoStep");
    if (d->failed) {
        qf_log(inst, QF_ERROR, "%s: instance failed earlier; terminate it", inst->name);
        return QF_ERROR;
    }
    if (!(h > 0.0) || !isfinite(h)) {
        qf_log(inst, QF_ERROR, "%s: DoStep at t = %s s: communication step size h = %s: must be > 0 and finite",
               inst->name, QF_REPR(t), QF_REPR(h));
        return QF_ERROR;
    }
    /* t must be the start time, then the previous point plus its step size (tolerance 1e-9 of
     * the time, at most 1e-6 of the step: the same rule as the pythonfmu flavour's wrapper) */
    if (!isfinite(t) || fabs(t - d->time) > fmin(1e-9 * fmax(1.0, fabs(d->time)), 1e-6 * h)) {
        qf_log(inst, QF_ERROR, "%s: DoStep: communication point t = %s s %s: expected %s s (the start time,"
               " then the previous communication point plus its step size)", inst->name, QF_REPR(t),
               t < d->time ? "goes backwards" : (isfinite(t) ? "jumps ahead" : "is not finite"), QF_REPR(d->time));
        return QF_ERROR;
    }
    if (qf_step(&d->v, qf_model_state(d), t, h, &err) != 0) {
        d->failed = 1;
        qf_log(inst, QF_ERROR, "%s: doStep failed at t = %s s: %s", inst->name, QF_REPR(t), err.msg);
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

static int check_vr(QfInstance *inst, const char *fn, unsigned int vr, QfType type) {
    if (vr >= QF_N_VARIABLES) {
        qf_log(inst, QF_ERROR, "%s: %s: unknown value reference %u (this FMU has 0..%d)", inst->name, fn, vr,
               QF_N_VARIABLES - 1);
        return 0;
    }
    QfType have = qf_info[vr].type;
    if (have != type && !(type == QF_INTEGER_OR_ENUMERATION && (have == QF_INTEGER || have == QF_ENUMERATION))) {
        qf_log(inst, QF_ERROR, "%s: %s: variable %s (value reference %u) is %s, not %s", inst->name, fn,
               qf_info[vr].name, vr, TYPE_NAMES[qf_info[vr].type], TYPE_NAMES[type]);
        return 0;
    }
    return 1;
}

int qf_get(QfInstance *inst, const char *fn, const unsigned int vr[], size_t n, QfType type, void *values) {
    if (n > 0 && (vr == NULL || values == NULL)) return QF_ERROR;
    for (size_t k = 0; k < n; k++) {
        if (!check_vr(inst, fn, vr[k], type)) return QF_ERROR;
        const char *src = (const char *)&inst->d->v + qf_info[vr[k]].offset;
        if (type == QF_REAL) memcpy((double *)values + k, src, sizeof(double));
        else memcpy((int *)values + k, src, sizeof(int));
    }
    return QF_OK;
}

int qf_set(QfInstance *inst, const char *fn, const unsigned int vr[], size_t n, QfType type, const void *values) {
    int mode = inst->d->mode;
    if (n > 0 && (vr == NULL || values == NULL)) return QF_ERROR;
    for (size_t k = 0; k < n; k++) {
        if (!check_vr(inst, fn, vr[k], type)) return QF_ERROR;
        const QfVarInfo *info = &qf_info[vr[k]];
        if (info->causality == QF_OUTPUT) {
            qf_log(inst, QF_ERROR, "%s: %s: %s is an output and cannot be set", inst->name, fn, info->name);
            return QF_ERROR;
        }
        if (info->causality == QF_PARAMETER && mode != QF_MODE_INSTANTIATED && mode != QF_MODE_INITIALIZATION) {
            qf_log(inst, QF_ERROR, "%s: %s: parameter %s (variability fixed) can be set only before"
                   " ExitInitializationMode", inst->name, fn, info->name);
            return QF_ERROR;
        }
        if (mode == QF_MODE_TERMINATED) return bad_mode(inst, fn);
        char *dst = (char *)&inst->d->v + info->offset;
        if (type == QF_REAL) memcpy(dst, (const double *)values + k, sizeof(double));
        else if (type == QF_BOOLEAN) { int b = ((const int *)values)[k] != 0; memcpy(dst, &b, sizeof b); }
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
    for (const char *c = QF_INSTANTIATION_TOKEN; *c; c++) h = (h ^ (unsigned char)*c) * 1099511628211ull;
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
               QF_MODEL_IDENTIFIER);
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
