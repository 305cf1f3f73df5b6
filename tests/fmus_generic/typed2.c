/* Typed2: an FMI 2.0 co-simulation test FMU of the standard's step semantics (no
 * step-semantics annotation): after doStep(t, h) the outputs are the values at t + h.
 * Every FMI 2.0 type.  Real: 0 k (parameter 1.0), 1 u (input 0.5), 2 x (output, state,
 * x(0) = 1: explicit Euler x += h*(k*u - x)), 3 y (output: k*u + x after the step).
 * Integer: 0 n (output: steps), 1 m (input 3), 2 mi (output: m*n), 3 phase (output,
 * Enumeration 1..3: n % 3 + 1).  Boolean: 0 odd (output: n odd), 1 b (input false),
 * 2 nb (output: not b).  String: 0 label (parameter "abc"), 1 tag (output: label, then
 * label + "!" once n > 2, then the input note), 2 note (input "").  Integer 4 stop_after (parameter 0): if > 0, the step that
 * makes n = stop_after returns Discard with fmi2Terminated true (the FMU asks to end the
 * simulation; fmi2LastSuccessfulTime t + h).  Other FMI 2.0 functions are stubs. */
#include <stdlib.h>
#include <string.h>
#include <stdio.h>
#include "fmi2Functions.h"

typedef struct {
    double r[4]; int i[5]; double t_last; int terminated; int b[3]; char label[64]; char note[64]; char tag[160];
    fmi2CallbackFunctions cb;
} Inst;

static void outputs(Inst *s) {
    s->r[3] = s->r[0] * s->r[1] + s->r[2];
    s->i[2] = s->i[1] * s->i[0];
    s->i[3] = s->i[0] % 3 + 1;
    s->b[0] = s->i[0] % 2 == 1;
    s->b[2] = !s->b[1];
    snprintf(s->tag, sizeof s->tag, "%s%s%s", s->label, s->i[0] > 2 ? "!" : "", s->note);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return "2.0"; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    if (type != fmi2CoSimulation) return NULL;
    Inst *s = (Inst *)calloc(1, sizeof(Inst));
    s->r[0] = 1.0; s->r[1] = 0.5; s->r[2] = 1.0;
    s->i[1] = 3;
    strcpy(s->label, "abc");
    s->cb = *cb;
    outputs(s);
    return s;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stopDef, fmi2Real stop) { return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { outputs((Inst *)c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2OK; }

static fmi2Status bad(Inst *s, const char *msg) {
    if (s->cb.logger) s->cb.logger(s->cb.componentEnvironment, "Typed2", fmi2Error, "logStatusError", msg);
    return fmi2Error;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Inst *s = (Inst *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] > 3) return bad(s, "no such Real"); v[k] = s->r[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Inst *s = (Inst *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] > 4) return bad(s, "no such Integer"); v[k] = s->i[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Inst *s = (Inst *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] > 2) return bad(s, "no such Boolean"); v[k] = s->b[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Inst *s = (Inst *)c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == 0) v[k] = s->label; else if (vr[k] == 1) v[k] = s->tag;
        else if (vr[k] == 2) v[k] = s->note; else return bad(s, "no such String");
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Inst *s = (Inst *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] > 1) return bad(s, "Real cannot be set"); s->r[vr[k]] = v[k]; }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Inst *s = (Inst *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] != 1 && vr[k] != 4) return bad(s, "Integer cannot be set"); s->i[vr[k]] = v[k]; }
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    Inst *s = (Inst *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] != 1) return bad(s, "Boolean cannot be set"); s->b[1] = v[k] != 0; }
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Inst *s = (Inst *)c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == 0) snprintf(s->label, sizeof s->label, "%s", v[k]);
        else if (vr[k] == 2) snprintf(s->note, sizeof s->note, "%s", v[k]);
        else return bad(s, "String cannot be set");
    }
    return fmi2OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    Inst *s = (Inst *)c;
    s->r[2] = s->r[2] + h * (s->r[0] * s->r[1] - s->r[2]);
    s->i[0] += 1;
    outputs(s);
    if (s->i[4] > 0 && s->i[0] >= s->i[4]) { s->terminated = 1; s->t_last = t + h; return fmi2Discard; }
    return fmi2OK;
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
