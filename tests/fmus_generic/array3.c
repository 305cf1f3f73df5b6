/* Array3: an FMI 3.0 co-simulation test FMU with array variables, standard step semantics.
 * vr 0 time; 1 n (UInt64 structural parameter 2: the size of A, u, x); 2 A (Float64
 * parameter [n, n], row-major "1 2 3 4"); 3 u (Float64 input [n], "0.5 -1"); 4 x (Float64
 * output [n], state x(0) = (1, 0): explicit Euler x += h*(A u - x)); 5 k (Int32 output [3]:
 * k[i] = steps * (i + 1)); 6 flags (Boolean output [2]: steps odd, steps even); 7 stop_after
 * (Int32 parameter 0: if > 0, the step that makes steps = stop_after sets terminateSimulation);
 * 8 s (Float64 output: x[0] + x[1]).  Other functions are stubs (built by the test). */
#include <stdlib.h>
#include <stdint.h>
#include "fmi3FunctionTypes.h"

typedef struct { double A[4], u[2], x[2], s; int32_t k[3], stop_after; bool flags[2]; int steps; } Inst;

static void outputs(Inst *s) {
    for (int i = 0; i < 3; i++) s->k[i] = s->steps * (i + 1);
    s->flags[0] = s->steps % 2 == 1;
    s->flags[1] = s->steps % 2 == 0;
    s->s = s->x[0] + s->x[1];
}

const char *fmi3GetVersion(void) { return "3.0"; }
fmi3Status fmi3SetDebugLogging(fmi3Instance i, fmi3Boolean on, size_t n, const fmi3String c[]) { return fmi3OK; }
fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res,
        fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
        const fmi3ValueReference req[], size_t nreq, fmi3InstanceEnvironment env, void *logMessage,
        void *intermediateUpdate) {
    Inst *s = (Inst *)calloc(1, sizeof(Inst));
    s->A[0] = 1; s->A[1] = 2; s->A[2] = 3; s->A[3] = 4;
    s->u[0] = 0.5; s->u[1] = -1; s->x[0] = 1; s->x[1] = 0;
    outputs(s);
    return s;
}
void fmi3FreeInstance(fmi3Instance i) { free(i); }
fmi3Status fmi3EnterInitializationMode(fmi3Instance i, fmi3Boolean tolDef, fmi3Float64 tol, fmi3Float64 t0,
        fmi3Boolean stopDef, fmi3Float64 stop) { return fmi3OK; }
fmi3Status fmi3ExitInitializationMode(fmi3Instance i) { outputs((Inst *)i); return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance i) { return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance i) { return fmi3OK; }

/* one value reference stands for all its values, in row-major order */
#define COPY(DST, SRC, N) for (int e = 0; e < (N); e++) { if (p >= nv) return fmi3Error; DST; p++; (void)SRC; }

fmi3Status fmi3GetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 v[], size_t nv) {
    Inst *s = (Inst *)i; size_t p = 0;
    for (size_t k = 0; k < nvr; k++) {
        switch (vr[k]) {
        case 0: COPY(v[p] = 0, 0, 1) break;
        case 2: COPY(v[p] = s->A[e], 0, 4) break;
        case 3: COPY(v[p] = s->u[e], 0, 2) break;
        case 4: COPY(v[p] = s->x[e], 0, 2) break;
        case 8: COPY(v[p] = s->s, 0, 1) break;
        default: return fmi3Error;
        }
    }
    return p == nv ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetUInt64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 v[], size_t nv) {
    size_t p = 0;
    for (size_t k = 0; k < nvr; k++) { if (vr[k] != 1) return fmi3Error; COPY(v[p] = 2, 0, 1) }
    return p == nv ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetInt32(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 v[], size_t nv) {
    Inst *s = (Inst *)i; size_t p = 0;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] == 5) { COPY(v[p] = s->k[e], 0, 3) } else if (vr[k] == 7) { COPY(v[p] = s->stop_after, 0, 1) }
        else return fmi3Error;
    }
    return p == nv ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetBoolean(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean v[], size_t nv) {
    Inst *s = (Inst *)i; size_t p = 0;
    for (size_t k = 0; k < nvr; k++) { if (vr[k] != 6) return fmi3Error; COPY(v[p] = s->flags[e], 0, 2) }
    return p == nv ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 v[], size_t nv) {
    Inst *s = (Inst *)i; size_t p = 0;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] == 2) { COPY(s->A[e] = v[p], 0, 4) } else if (vr[k] == 3) { COPY(s->u[e] = v[p], 0, 2) }
        else return fmi3Error;
    }
    return p == nv ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetInt32(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 v[], size_t nv) {
    Inst *s = (Inst *)i; size_t p = 0;
    for (size_t k = 0; k < nvr; k++) { if (vr[k] != 7) return fmi3Error; COPY(s->stop_after = v[p], 0, 1) }
    return p == nv ? fmi3OK : fmi3Error;
}

fmi3Status fmi3DoStep(fmi3Instance i, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSet,
        fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
        fmi3Float64 *lastSuccessfulTime) {
    Inst *s = (Inst *)i;
    double a0 = s->A[0] * s->u[0] + s->A[1] * s->u[1], a1 = s->A[2] * s->u[0] + s->A[3] * s->u[1];
    s->x[0] = s->x[0] + h * (a0 - s->x[0]);
    s->x[1] = s->x[1] + h * (a1 - s->x[1]);
    s->steps += 1;
    outputs(s);
    *eventHandlingNeeded = fmi3False; *earlyReturn = fmi3False;
    *terminateSimulation = s->stop_after > 0 && s->steps >= s->stop_after;
    *lastSuccessfulTime = t + h;
    return fmi3OK;
}
