/* quadfmu_fmi2.c -- FMI 2.0 co-simulation entry points of a native quadfmu FMU.
 * Thin: every call goes to the FMI-independent core (quadfmu_core.c). */
#include <string.h>

#include "fmi2Functions.h"
#include "quadfmu_core.h"

#define INST ((QfInstance *)c)
/* NULL or a freed instance (qf_alive): fmi2Error (a freed one's logger went with it: no message) */
#define CHECK(c) do { if (!qf_alive((QfInstance *)(c))) return fmi2Error; } while (0)

/* The message is passed as the format (as the Reference FMUs do: hosts that do not format
 * varargs, e.g. Python callbacks, see the text); a '%' is doubled so formatting hosts print it. */
static void log_fmi2(const QfInstance *inst, int status, const char *category, const char *message) {
    char escaped[4 * MK_ERROR_SIZE];
    size_t k = 0;
    fmi2CallbackLogger logger = (fmi2CallbackLogger)inst->host_logger;
    if (logger == NULL) return;
    for (const char *c = message; *c && k + 2 < sizeof escaped; c++) {
        if (*c == '%') escaped[k++] = '%';
        escaped[k++] = *c;
    }
    escaped[k] = '\0';
    logger((fmi2ComponentEnvironment)inst->host_env, inst->name, (fmi2Status)status, category, escaped);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[]) {
    CHECK(c);
    (void)n, (void)categories;
    INST->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)resources, (void)visible;
    void *logger = functions ? (void *)functions->logger : NULL;
    void *env = functions ? functions->componentEnvironment : NULL;
    if (type != fmi2CoSimulation) {
        QfInstance probe = {(char *)(name ? name : "?"), log_fmi2, logger, env, 1, NULL, 0};
        qf_log(&probe, QF_ERROR, "%s: fmi2Instantiate: Model Exchange requested; %s is a co-simulation FMU only",
               probe.name, MK_MODEL_IDENTIFIER);
        return NULL;
    }
    return qf_instantiate(name, guid, log_fmi2, logger, env, loggingOn != fmi2False);
}

void fmi2FreeInstance(fmi2Component c) { qf_free(INST); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    CHECK(c);
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    return (fmi2Status)qf_setup_experiment(INST, startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { CHECK(c); return (fmi2Status)qf_enter_initialization(INST); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { CHECK(c); return (fmi2Status)qf_exit_initialization(INST); }
fmi2Status fmi2Terminate(fmi2Component c) { CHECK(c); return (fmi2Status)qf_terminate(INST); }
fmi2Status fmi2Reset(fmi2Component c) { CHECK(c); return (fmi2Status)qf_reset(INST); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    CHECK(c);
    return (fmi2Status)qf_get(INST, "fmi2GetReal", vr, n, MK_REAL, value);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    CHECK(c);
    return (fmi2Status)qf_get(INST, "fmi2GetInteger", vr, n, MK_INTEGER_OR_ENUMERATION, value);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    CHECK(c);
    return (fmi2Status)qf_get(INST, "fmi2GetBoolean", vr, n, MK_BOOLEAN, value);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    CHECK(c);
    (void)vr, (void)value;
    return n == 0 ? fmi2OK : (fmi2Status)qf_unsupported(INST, "fmi2GetString (this FMU has no String variables)");
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    CHECK(c);
    return (fmi2Status)qf_set(INST, "fmi2SetReal", vr, n, MK_REAL, value);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    CHECK(c);
    return (fmi2Status)qf_set(INST, "fmi2SetInteger", vr, n, MK_INTEGER_OR_ENUMERATION, value);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    CHECK(c);
    return (fmi2Status)qf_set(INST, "fmi2SetBoolean", vr, n, MK_BOOLEAN, value);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    CHECK(c);
    (void)vr, (void)value;
    return n == 0 ? fmi2OK : (fmi2Status)qf_unsupported(INST, "fmi2SetString (this FMU has no String variables)");
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) { CHECK(c); return (fmi2Status)qf_get_state(INST, state); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) { CHECK(c); return (fmi2Status)qf_set_state(INST, state); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) { CHECK(c); return (fmi2Status)qf_free_state(INST, state); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    CHECK(c);
    (void)state;
    if (size == NULL) return fmi2Error;
    *size = qf_serialized_size();
    return fmi2OK;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    CHECK(c);
    return (fmi2Status)qf_serialize(INST, state, bytes, size);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    CHECK(c);
    return (fmi2Status)qf_deserialize(INST, bytes, size, state);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    CHECK(c);
    (void)u, (void)nu, (void)z, (void)nz, (void)dv, (void)dz;
    return (fmi2Status)qf_unsupported(INST, "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    CHECK(c);
    (void)vr, (void)n, (void)order, (void)value;
    return (fmi2Status)qf_unsupported(INST, "fmi2SetRealInputDerivatives (canInterpolateInputs is false)");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    CHECK(c);
    (void)vr, (void)n, (void)order, (void)value;
    return (fmi2Status)qf_unsupported(INST, "fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder is 0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    CHECK(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)qf_do_step(INST, t, h);
}
fmi2Status fmi2CancelStep(fmi2Component c) { CHECK(c); return (fmi2Status)qf_unsupported(INST, "fmi2CancelStep (DoStep never returns Pending)"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    CHECK(c);
    (void)s, (void)value;
    return (fmi2Status)qf_unsupported(INST, "fmi2GetStatus (DoStep never returns Pending)");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    CHECK(c);
    if (s == fmi2LastSuccessfulTime && value != NULL) {
        *value = INST->d->time;
        return fmi2OK;
    }
    return (fmi2Status)qf_unsupported(INST, "fmi2GetRealStatus (only fmi2LastSuccessfulTime)");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    CHECK(c);
    (void)s, (void)value;
    return (fmi2Status)qf_unsupported(INST, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    CHECK(c);
    if (s == fmi2Terminated && value != NULL) {
        *value = fmi2False;
        return fmi2OK;
    }
    return (fmi2Status)qf_unsupported(INST, "fmi2GetBooleanStatus (only fmi2Terminated)");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    CHECK(c);
    (void)s, (void)value;
    return (fmi2Status)qf_unsupported(INST, "fmi2GetStringStatus");
}
