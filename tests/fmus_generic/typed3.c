/* Typed3: an FMI 3.0 co-simulation test FMU, standard step semantics, FMI 3.0 scalar types.
 * vr 0 time; 1 k (Float64 parameter 1.0); 2 u (Float32 input 0.5); 3 x (Float64 output:
 * x += h*(k*u - x), x(0) = 1); 4 n (Int8 output: steps, wraps); 5 big (UInt64 output:
 * 2^60 + n); 6 i16 (Int16 input 3); 7 m (Int64 output: i16 * n); 8 odd (Boolean output);
 * 9 f32 (Float32 output: (float)x); 10 mode (Enumeration output: n % 3 + 1); 11 u8 (UInt8
 * input 7); 12 u32 (UInt32 output: u8 + n).  Other functions are stubs (built by the test). */
#include <stdlib.h>
#include <stdint.h>
#include "fmi3FunctionTypes.h"

typedef struct { double k, x; float u, f32; int8_t n; uint64_t big; int16_t i16; int64_t m, mode;
                 bool odd; uint8_t u8; uint32_t u32; int steps; } Inst;

static void outputs(Inst *s) {
    s->n = (int8_t)s->steps;
    s->big = ((uint64_t)1 << 60) + (uint64_t)s->steps;
    s->m = (int64_t)s->i16 * s->steps;
    s->odd = s->steps % 2 == 1;
    s->f32 = (float)s->x;
    s->mode = s->steps % 3 + 1;
    s->u32 = (uint32_t)s->u8 + (uint32_t)s->steps;
}

const char *fmi3GetVersion(void) { return "3.0"; }
fmi3Status fmi3SetDebugLogging(fmi3Instance i, fmi3Boolean on, size_t n, const fmi3String c[]) { return fmi3OK; }
fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res,
        fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
        const fmi3ValueReference req[], size_t nreq, fmi3InstanceEnvironment env, void *logMessage,
        void *intermediateUpdate) {
    Inst *s = (Inst *)calloc(1, sizeof(Inst));
    s->k = 1.0; s->x = 1.0; s->u = 0.5f; s->i16 = 3; s->u8 = 7;
    outputs(s);
    return s;
}
void fmi3FreeInstance(fmi3Instance i) { free(i); }
fmi3Status fmi3EnterInitializationMode(fmi3Instance i, fmi3Boolean tolDef, fmi3Float64 tol, fmi3Float64 t0,
        fmi3Boolean stopDef, fmi3Float64 stop) { return fmi3OK; }
fmi3Status fmi3ExitInitializationMode(fmi3Instance i) { outputs((Inst *)i); return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance i) { return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance i) { return fmi3OK; }

#define GETTER(NAME, T, CASES) \
fmi3Status NAME(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, T v[], size_t nv) { \
    Inst *s = (Inst *)i; \
    for (size_t k = 0; k < nvr; k++) { switch (vr[k]) { CASES default: return fmi3Error; } } \
    return fmi3OK; }
GETTER(fmi3GetFloat64, fmi3Float64, case 0: v[k] = 0; break; case 1: v[k] = s->k; break; case 3: v[k] = s->x; break;)
GETTER(fmi3GetFloat32, fmi3Float32, case 2: v[k] = s->u; break; case 9: v[k] = s->f32; break;)
GETTER(fmi3GetInt8, fmi3Int8, case 4: v[k] = s->n; break;)
GETTER(fmi3GetUInt64, fmi3UInt64, case 5: v[k] = s->big; break;)
GETTER(fmi3GetInt16, fmi3Int16, case 6: v[k] = s->i16; break;)
GETTER(fmi3GetInt64, fmi3Int64, case 7: v[k] = s->m; break; case 10: v[k] = s->mode; break;)
GETTER(fmi3GetBoolean, fmi3Boolean, case 8: v[k] = s->odd; break;)
GETTER(fmi3GetUInt8, fmi3UInt8, case 11: v[k] = s->u8; break;)
GETTER(fmi3GetUInt32, fmi3UInt32, case 12: v[k] = s->u32; break;)

#define SETTER(NAME, T, CASES) \
fmi3Status NAME(fmi3Instance i, const fmi3ValueReference vr[], size_t nvr, const T v[], size_t nv) { \
    Inst *s = (Inst *)i; \
    for (size_t k = 0; k < nvr; k++) { switch (vr[k]) { CASES default: return fmi3Error; } } \
    return fmi3OK; }
SETTER(fmi3SetFloat64, fmi3Float64, case 1: s->k = v[k]; break;)
SETTER(fmi3SetFloat32, fmi3Float32, case 2: s->u = v[k]; break;)
SETTER(fmi3SetInt16, fmi3Int16, case 6: s->i16 = v[k]; break;)
SETTER(fmi3SetUInt8, fmi3UInt8, case 11: s->u8 = v[k]; break;)

fmi3Status fmi3DoStep(fmi3Instance i, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSet,
        fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
        fmi3Float64 *lastSuccessfulTime) {
    Inst *s = (Inst *)i;
    s->x = s->x + h * (s->k * (double)s->u - s->x);
    s->steps += 1;
    outputs(s);
    *eventHandlingNeeded = fmi3False; *terminateSimulation = fmi3False; *earlyReturn = fmi3False;
    *lastSuccessfulTime = t + h;
    return fmi3OK;
}
