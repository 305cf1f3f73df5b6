/* Generic orchestrator test FMU, FMI 3.0 co-simulation, Float64 only.
 * vr 0 time (independent), 1 u (input), 2 k (parameter, 2.0),
 * 3 y = k*u sampled at doStep(t), 4 t_step = t of the last doStep,
 * 5 n = number of steps, 6 stop_after (parameter 0: if > 0, the step that makes n =
 * stop_after sets terminateSimulation).  Other FMI 3 functions are stubs (built by the test). */
#include <stdlib.h>
#include <string.h>
#include <stdio.h>
#include "fmi3FunctionTypes.h"

typedef void (*logcb)(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String);
typedef struct { double v[7]; logcb log; fmi3InstanceEnvironment env; } Inst;

const char *fmi3GetVersion(void) { return "3.0"; }
fmi3Status fmi3SetDebugLogging(fmi3Instance i, fmi3Boolean on, size_t n, const fmi3String c[]) { return fmi3OK; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res,
        fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
        const fmi3ValueReference req[], size_t nreq, fmi3InstanceEnvironment env, void *logMessage,
        void *intermediateUpdate) {
    Inst *s = (Inst *)calloc(1, sizeof(Inst));
    s->v[2] = 2.0;
    s->log = (logcb)logMessage;
    s->env = env;
    return s;
}
void fmi3FreeInstance(fmi3Instance i) { free(i); }
fmi3Status fmi3EnterInitializationMode(fmi3Instance i, fmi3Boolean tolDef, fmi3Float64 tol, fmi3Float64 t0,
        fmi3Boolean stopDef, fmi3Float64 stop) { ((Inst *)i)->v[0] = t0; return fmi3OK; }
fmi3Status fmi3ExitInitializationMode(fmi3Instance i) { return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance i) { return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance i) { return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[], size_t nv) {
    Inst *s = (Inst *)i;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] > 6) return fmi3Error;
        values[k] = s->v[vr[k]];
    }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[], size_t nv) {
    Inst *s = (Inst *)i;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] != 1 && vr[k] != 2 && vr[k] != 6) {
            if (s->log) s->log(s->env, fmi3Error, "logStatusError", "variable cannot be set");
            return fmi3Error;
        }
        s->v[vr[k]] = values[k];
    }
    return fmi3OK;
}
fmi3Status fmi3DoStep(fmi3Instance i, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSet,
        fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
        fmi3Float64 *lastSuccessfulTime) {
    Inst *s = (Inst *)i;
    s->v[3] = s->v[2] * s->v[1];
    s->v[4] = t;
    s->v[5] += 1.0;
    s->v[0] = t + h;
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = s->v[6] > 0 && s->v[5] >= s->v[6];
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = t + h;
    return fmi3OK;
}
