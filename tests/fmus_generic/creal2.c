/* CReal2: an FMI 2.0 co-simulation test FMU with Real variables only (the fmi backend's raw
 * path and its C step helper, orchestrator/backends/cstep.c), standard step semantics.
 * Real: 0 u (input 0), 1 x (output, state x(0) = 1: x += h*(u - x)), 2 y (output: u + x + t + h
 * after the step), 3 mode (parameter 0), 4 fail_at (parameter 1e9).  From the first step with
 * t >= fail_at, mode 1: fmi2DoStep returns Error (logged); 2: Discard with fmi2Terminated true
 * (the FMU asks to end the simulation; fmi2LastSuccessfulTime t + h); 3: y is NaN; 4: fmi2SetReal
 * returns Error; 5: fmi2GetReal returns Error; 6: every call returns Warning (the run goes on);
 * 7: fmi2DoStep returns Fatal; 8: y is 1e301 (finite, and so is their sum: the run goes on);
 * 9: x and y are 1e308 (finite; their sum is inf: the loop's non-finite check fails).
 * Other FMI 2.0 functions are stubs. */
#include <stdlib.h>
#include <math.h>
#include "fmi2Functions.h"

typedef struct { double r[5]; double t; double t_last; int terminated; fmi2CallbackFunctions cb; } Inst;

static int failing(Inst *s, int mode) { return (int)s->r[3] == mode && s->t >= s->r[4]; }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return "2.0"; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    if (type != fmi2CoSimulation) return NULL;
    Inst *s = (Inst *)calloc(1, sizeof(Inst));
    s->r[1] = 1.0; s->r[2] = 1.0; s->r[4] = 1e9; s->t = -1e300;
    s->cb = *cb;
    return s;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stopDef, fmi2Real stop) { return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2OK; }

static fmi2Status bad(Inst *s, fmi2Status st, const char *msg) {
    if (s->cb.logger) s->cb.logger(s->cb.componentEnvironment, "CReal2", st, "logStatusError", msg);
    return st;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Inst *s = (Inst *)c;
    if (failing(s, 5)) return bad(s, fmi2Error, "deliberate GetReal failure");
    for (size_t k = 0; k < n; k++) { if (vr[k] > 4) return bad(s, fmi2Error, "no such Real"); v[k] = s->r[vr[k]]; }
    return failing(s, 6) ? fmi2Warning : fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Inst *s = (Inst *)c;
    if (failing(s, 4)) return bad(s, fmi2Error, "deliberate SetReal failure");
    for (size_t k = 0; k < n; k++) {
        if (vr[k] != 0 && vr[k] != 3 && vr[k] != 4) return bad(s, fmi2Error, "Real cannot be set");
        s->r[vr[k]] = v[k];
    }
    return failing(s, 6) ? fmi2Warning : fmi2OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    Inst *s = (Inst *)c;
    s->t = t;
    if (failing(s, 1)) return bad(s, fmi2Error, "deliberate DoStep error");
    if (failing(s, 7)) return bad(s, fmi2Fatal, "deliberate DoStep fatal");
    s->r[1] = s->r[1] + h * (s->r[0] - s->r[1]);
    s->r[2] = s->r[0] + s->r[1] + t + h;
    if (failing(s, 3)) s->r[2] = NAN;
    if (failing(s, 8)) s->r[2] = 1e301;
    if (failing(s, 9)) { s->r[1] = 1e308; s->r[2] = 1e308; }
    if (failing(s, 2)) { s->terminated = 1; s->t_last = t + h; return fmi2Discard; }
    return failing(s, 6) ? fmi2Warning : fmi2OK;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    if (k != fmi2Terminated) return fmi2Discard;
    *v = ((Inst *)c)->terminated;
    return fmi2OK;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Inst *)c)->t_last;
    return fmi2OK;
}
