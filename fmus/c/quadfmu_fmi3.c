/* quadfmu_fmi3.c -- FMI 3.0 co-simulation entry points of a native quadfmu FMU.
 * Thin: every call goes to the FMI-independent core (quadfmu_core.c).  The independent
 * variable `time` has the value reference MK_N_VARIABLES (after the table's variables).
 * Model Exchange, Scheduled Execution, event mode, clocks and derivatives are not
 * provided: those calls return NULL / fmi3Error with a message. */
#include <limits.h>
#include <string.h>

#include "fmi3Functions.h"
#include "quadfmu_core.h"

#define INST ((QfInstance *)instance)
/* NULL or a freed instance (qf_alive): fmi3Error (a freed one's logger went with it: no message) */
#define CHECK() do { if (!qf_alive(INST)) return fmi3Error; } while (0)
#define VR_TIME ((fmi3ValueReference)MK_N_VARIABLES)

static void log_fmi3(const QfInstance *inst, int status, const char *category, const char *message) {
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)inst->host_logger;
    if (logger != NULL) logger((fmi3InstanceEnvironment)inst->host_env, (fmi3Status)status, category, message);
}

static fmi3Instance refuse(fmi3String name, fmi3InstanceEnvironment env, fmi3LogMessageCallback logger,
                           const char *what) {
    QfInstance probe = {(char *)(name ? name : "?"), log_fmi3, (void *)logger, env, 1, NULL, 0};
    qf_log(&probe, QF_ERROR, "%s: %s requested; %s is a co-simulation FMU only", probe.name, what,
           MK_MODEL_IDENTIFIER);
    return NULL;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t n, const fmi3String categories[]) {
    CHECK();
    (void)n, (void)categories;
    INST->logging_on = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback logMessage) {
    (void)token, (void)resources, (void)visible, (void)loggingOn;
    return refuse(name, env, logMessage, "fmi3InstantiateModelExchange: Model Exchange");
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference required[],
                                         size_t nRequired, fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resources, (void)visible, (void)earlyReturnAllowed, (void)required, (void)nRequired, (void)intermediateUpdate;
    if (eventModeUsed) return refuse(name, env, logMessage, "fmi3InstantiateCoSimulation: event mode");
    return qf_instantiate(name, token, log_fmi3, (void *)logMessage, env, loggingOn);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)token, (void)resources, (void)visible, (void)loggingOn, (void)clockUpdate, (void)lockPreemption,
        (void)unlockPreemption;
    return refuse(name, env, logMessage, "fmi3InstantiateScheduledExecution: Scheduled Execution");
}

void fmi3FreeInstance(fmi3Instance instance) { qf_free(INST); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    CHECK();
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    int st = qf_setup_experiment(INST, startTime);
    return (fmi3Status)(st != QF_OK ? st : qf_enter_initialization(INST));
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { CHECK(); return (fmi3Status)qf_exit_initialization(INST); }
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { CHECK(); return (fmi3Status)qf_unsupported(INST, "fmi3EnterEventMode (hasEventMode is false)"); }
fmi3Status fmi3Terminate(fmi3Instance instance) { CHECK(); return (fmi3Status)qf_terminate(INST); }
fmi3Status fmi3Reset(fmi3Instance instance) { CHECK(); return (fmi3Status)qf_reset(INST); }

/* ---- variables ------------------------------------------------------------- */
fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nValues) {
    CHECK();
    if (nValues < nvr) return (fmi3Status)qf_unsupported(INST, "fmi3GetFloat64 with nValues < nValueReferences (arrays)");
    for (size_t k = 0; k < nvr; k++) {   /* runs of table variables in one call; time by hand */
        if (vr[k] == VR_TIME) {
            values[k] = INST->d->time;
            continue;
        }
        size_t j = k;
        while (j < nvr && vr[j] != VR_TIME) j++;
        int st = qf_get(INST, "fmi3GetFloat64", vr + k, j - k, MK_REAL, values + k);
        if (st != QF_OK) return (fmi3Status)st;
        k = j - 1;
    }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[],
                          size_t nValues) {
    CHECK();
    if (nValues < nvr) return (fmi3Status)qf_unsupported(INST, "fmi3SetFloat64 with nValues < nValueReferences (arrays)");
    for (size_t k = 0; k < nvr; k++)
        if (vr[k] == VR_TIME) {
            qf_log(INST, QF_ERROR, "%s: fmi3SetFloat64: time (the independent variable) cannot be set", INST->name);
            return fmi3Error;
        }
    return (fmi3Status)qf_set(INST, "fmi3SetFloat64", vr, nvr, MK_REAL, values);
}
fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[], size_t nValues) {
    CHECK();
    if (nValues < nvr) return fmi3Error;
    return (fmi3Status)qf_get(INST, "fmi3GetInt32", vr, nvr, MK_INTEGER, values);
}
fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 values[],
                        size_t nValues) {
    CHECK();
    if (nValues < nvr) return fmi3Error;
    return (fmi3Status)qf_set(INST, "fmi3SetInt32", vr, nvr, MK_INTEGER, values);
}
/* Boolean (fmi3Boolean) and Enumeration (fmi3Int64) variables are stored as int: one value at a
 * time, converted; IN_RANGE(x) is what an int can hold, TO_INT(x) the stored value */
#define CONVERTED_GET(Fn, T, QFTYPE)                                                                      \
    fmi3Status Fn(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, T values[], size_t nValues) { \
        CHECK();                                                                                          \
        if (nValues < nvr) return fmi3Error;                                                              \
        for (size_t k = 0; k < nvr; k++) {                                                                \
            int x;                                                                                        \
            int st = qf_get(INST, #Fn, vr + k, 1, QFTYPE, &x);                                            \
            if (st != QF_OK) return (fmi3Status)st;                                                       \
            values[k] = (T)x;                                                                             \
        }                                                                                                 \
        return fmi3OK;                                                                                    \
    }
#define CONVERTED_SET(Fn, T, QFTYPE, IN_RANGE, TO_INT)                                                    \
    fmi3Status Fn(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const T values[],     \
                  size_t nValues) {                                                                       \
        CHECK();                                                                                          \
        if (nValues < nvr) return fmi3Error;                                                              \
        for (size_t k = 0; k < nvr; k++) {                                                                \
            if (!(IN_RANGE(values[k]))) {                                                                 \
                qf_log(INST, QF_ERROR, "%s: " #Fn ": value %lld of value reference %u is out of this "     \
                       "FMU's range (32 bit)", INST->name, (long long)values[k], vr[k]);                  \
                return fmi3Error;                                                                         \
            }                                                                                             \
            int x = TO_INT(values[k]);                                                                    \
            int st = qf_set(INST, #Fn, vr + k, 1, QFTYPE, &x);                                            \
            if (st != QF_OK) return (fmi3Status)st;                                                       \
        }                                                                                                 \
        return fmi3OK;                                                                                    \
    }
#define ANY(x) 1
#define BOOL_TO_INT(x) ((x) ? 1 : 0)
#define INT_RANGE(x) ((x) >= INT_MIN && (x) <= INT_MAX)
#define TO_INT(x) ((int)(x))
CONVERTED_GET(fmi3GetBoolean, fmi3Boolean, MK_BOOLEAN)
CONVERTED_SET(fmi3SetBoolean, fmi3Boolean, MK_BOOLEAN, ANY, BOOL_TO_INT)
CONVERTED_GET(fmi3GetInt64, fmi3Int64, MK_ENUMERATION)
CONVERTED_SET(fmi3SetInt64, fmi3Int64, MK_ENUMERATION, INT_RANGE, TO_INT)

/* types this framework has no variables of: zero references are fine, any other is an error */
#define NO_SUCH_TYPE(Fn, T, CONST)                                                                        \
    fmi3Status Fn(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, CONST T values[],     \
                  size_t nValues) {                                                                       \
        CHECK();                                                                                          \
        (void)vr, (void)values, (void)nValues;                                                            \
        return nvr == 0 ? fmi3OK : (fmi3Status)qf_unsupported(INST, #Fn " (this FMU has no such variables)"); \
    }
NO_SUCH_TYPE(fmi3GetFloat32, fmi3Float32, )
NO_SUCH_TYPE(fmi3GetInt8, fmi3Int8, )
NO_SUCH_TYPE(fmi3GetUInt8, fmi3UInt8, )
NO_SUCH_TYPE(fmi3GetInt16, fmi3Int16, )
NO_SUCH_TYPE(fmi3GetUInt16, fmi3UInt16, )
NO_SUCH_TYPE(fmi3GetUInt32, fmi3UInt32, )
NO_SUCH_TYPE(fmi3GetUInt64, fmi3UInt64, )
NO_SUCH_TYPE(fmi3GetString, fmi3String, )
NO_SUCH_TYPE(fmi3SetFloat32, fmi3Float32, const)
NO_SUCH_TYPE(fmi3SetInt8, fmi3Int8, const)
NO_SUCH_TYPE(fmi3SetUInt8, fmi3UInt8, const)
NO_SUCH_TYPE(fmi3SetInt16, fmi3Int16, const)
NO_SUCH_TYPE(fmi3SetUInt16, fmi3UInt16, const)
NO_SUCH_TYPE(fmi3SetUInt32, fmi3UInt32, const)
NO_SUCH_TYPE(fmi3SetUInt64, fmi3UInt64, const)
NO_SUCH_TYPE(fmi3SetString, fmi3String, const)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t sizes[],
                         fmi3Binary values[], size_t nValues) {
    CHECK();
    (void)vr, (void)sizes, (void)values, (void)nValues;
    return nvr == 0 ? fmi3OK : (fmi3Status)qf_unsupported(INST, "fmi3GetBinary (this FMU has no such variables)");
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t sizes[],
                         const fmi3Binary values[], size_t nValues) {
    CHECK();
    (void)vr, (void)sizes, (void)values, (void)nValues;
    return nvr == 0 ? fmi3OK : (fmi3Status)qf_unsupported(INST, "fmi3SetBinary (this FMU has no such variables)");
}
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    CHECK();
    (void)vr, (void)values;
    return nvr == 0 ? fmi3OK : (fmi3Status)qf_unsupported(INST, "fmi3GetClock (this FMU has no clocks)");
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    CHECK();
    (void)vr, (void)values;
    return nvr == 0 ? fmi3OK : (fmi3Status)qf_unsupported(INST, "fmi3SetClock (this FMU has no clocks)");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr, size_t *n) {
    CHECK();
    (void)vr, (void)n;
    return (fmi3Status)qf_unsupported(INST, "fmi3GetNumberOfVariableDependencies (see ModelStructure)");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndices[],
                                       fmi3ValueReference independents[], size_t independentIndices[],
                                       fmi3DependencyKind kinds[], size_t n) {
    CHECK();
    (void)dependent, (void)elementIndices, (void)independents, (void)independentIndices, (void)kinds, (void)n;
    return (fmi3Status)qf_unsupported(INST, "fmi3GetVariableDependencies (see ModelStructure)");
}

/* ---- FMU states ------------------------------------------------------------ */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state) { CHECK(); return (fmi3Status)qf_get_state(INST, state); }
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) { CHECK(); return (fmi3Status)qf_set_state(INST, state); }
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state) { CHECK(); return (fmi3Status)qf_free_state(INST, state); }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size) {
    CHECK();
    (void)state;
    if (size == NULL) return fmi3Error;
    *size = qf_serialized_size();
    return fmi3OK;
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte bytes[], size_t size) {
    CHECK();
    return (fmi3Status)qf_serialize(INST, state, (char *)bytes, size);
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte bytes[], size_t size, fmi3FMUState *state) {
    CHECK();
    return (fmi3Status)qf_deserialize(INST, (const char *)bytes, size, state);
}

/* ---- not provided ---------------------------------------------------------- */
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu,
                                        const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    CHECK();
    (void)u, (void)nu, (void)k, (void)nk, (void)seed, (void)nSeed, (void)sensitivity, (void)nSensitivity;
    return (fmi3Status)qf_unsupported(INST, "fmi3GetDirectionalDerivative");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu,
                                    const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    CHECK();
    (void)u, (void)nu, (void)k, (void)nk, (void)seed, (void)nSeed, (void)sensitivity, (void)nSensitivity;
    return (fmi3Status)qf_unsupported(INST, "fmi3GetAdjointDerivative");
}
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { CHECK(); return (fmi3Status)qf_unsupported(INST, "fmi3EnterConfigurationMode (no structural parameters)"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { CHECK(); return (fmi3Status)qf_unsupported(INST, "fmi3ExitConfigurationMode (no structural parameters)"); }

#define NO_CLOCK_FN(Fn, ...)                                                  \
    fmi3Status Fn(fmi3Instance instance, __VA_ARGS__) {                       \
        CHECK();                                                              \
        return (fmi3Status)qf_unsupported(INST, #Fn " (this FMU has no clocks)"); \
    }
NO_CLOCK_FN(fmi3GetIntervalDecimal, const fmi3ValueReference vr[], size_t n, fmi3Float64 i[], fmi3IntervalQualifier q[])
NO_CLOCK_FN(fmi3GetIntervalFraction, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[], fmi3UInt64 r[],
            fmi3IntervalQualifier q[])
NO_CLOCK_FN(fmi3GetShiftDecimal, const fmi3ValueReference vr[], size_t n, fmi3Float64 s[])
NO_CLOCK_FN(fmi3GetShiftFraction, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[], fmi3UInt64 r[])
NO_CLOCK_FN(fmi3SetIntervalDecimal, const fmi3ValueReference vr[], size_t n, const fmi3Float64 i[])
NO_CLOCK_FN(fmi3SetIntervalFraction, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 c[], const fmi3UInt64 r[])
NO_CLOCK_FN(fmi3SetShiftDecimal, const fmi3ValueReference vr[], size_t n, const fmi3Float64 s[])
NO_CLOCK_FN(fmi3SetShiftFraction, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 c[], const fmi3UInt64 r[])

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { CHECK(); return (fmi3Status)qf_unsupported(INST, "fmi3EvaluateDiscreteStates"); }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *c,
                                    fmi3Boolean *d, fmi3Boolean *e, fmi3Float64 *f) {
    CHECK();
    (void)a, (void)b, (void)c, (void)d, (void)e, (void)f;
    return (fmi3Status)qf_unsupported(INST, "fmi3UpdateDiscreteStates (hasEventMode is false)");
}

/* Model Exchange functions: never reached (fmi3InstantiateModelExchange returns NULL) */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { CHECK(); return (fmi3Status)qf_unsupported(INST, "fmi3EnterContinuousTimeMode"); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSet, fmi3Boolean *enter, fmi3Boolean *term) {
    CHECK();
    (void)noSet, (void)enter, (void)term;
    return (fmi3Status)qf_unsupported(INST, "fmi3CompletedIntegratorStep");
}
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) { CHECK(); (void)time; return (fmi3Status)qf_unsupported(INST, "fmi3SetTime"); }
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t n) { CHECK(); (void)x, (void)n; return (fmi3Status)qf_unsupported(INST, "fmi3SetContinuousStates"); }
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 d[], size_t n) { CHECK(); (void)d, (void)n; return (fmi3Status)qf_unsupported(INST, "fmi3GetContinuousStateDerivatives"); }
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 e[], size_t n) { CHECK(); (void)e, (void)n; return (fmi3Status)qf_unsupported(INST, "fmi3GetEventIndicators"); }
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) { CHECK(); (void)x, (void)n; return (fmi3Status)qf_unsupported(INST, "fmi3GetContinuousStates"); }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) { CHECK(); (void)x, (void)n; return (fmi3Status)qf_unsupported(INST, "fmi3GetNominalsOfContinuousStates"); }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) {
    CHECK();
    if (n == NULL) return fmi3Error;
    *n = 0;
    return fmi3OK;
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) {
    CHECK();
    if (n == NULL) return fmi3Error;
    *n = 0;
    return fmi3OK;
}

/* ---- co-simulation --------------------------------------------------------- */
fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    CHECK();
    if (INST->d->mode == QF_MODE_STEP) return fmi3OK;   /* no event mode: already there after initialisation */
    return (fmi3Status)qf_unsupported(INST, "fmi3EnterStepMode outside Step Mode (hasEventMode is false)");
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 order[], fmi3Float64 values[], size_t nValues) {
    CHECK();
    (void)vr, (void)nvr, (void)order, (void)values, (void)nValues;
    return (fmi3Status)qf_unsupported(INST, "fmi3GetOutputDerivatives (maxOutputDerivativeOrder is 0)");
}
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    CHECK();
    (void)noSetFMUStatePriorToCurrentPoint;
    int st = qf_do_step(INST, t, h);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = INST->d->time;
    return (fmi3Status)st;
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clock, fmi3Float64 t) {
    CHECK();
    (void)clock, (void)t;
    return (fmi3Status)qf_unsupported(INST, "fmi3ActivateModelPartition (not Scheduled Execution)");
}
