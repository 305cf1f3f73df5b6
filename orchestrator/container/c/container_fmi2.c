/* container_fmi2.c: the FMI 2.0 co-simulation interface of a container FMU (container.h does the
 * work). No state of its own besides the host's callbacks. */
#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 200809L
#endif
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "container.h"
#include "fmi2Functions.h"

typedef struct {
    ct_container *ct;
    fmi2CallbackFunctions cb;
    char name[256];
} c2;

/* the message as the format, any % doubled: hosts that print the format without formatting it
 * (a valid reading of the standard's varargs logger) show the text */
static void host_log(void *env, int status, const char *category, const char *message)
{
    c2 *c = (c2 *)env;
    char buf[4096];
    size_t k = 0;
    for (; *message && k + 2 < sizeof buf; message++) {
        if (*message == '%') buf[k++] = '%';
        buf[k++] = *message;
    }
    buf[k] = 0;
    if (c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, (fmi2Status)status, category, buf);
}

/* file:///path or file:/path (percent escapes decoded) to a path; NULL if not a file URI */
static int uri_to_path(const char *uri, char *out, size_t n)
{
    const char *p = uri;
    size_t k = 0;
    if (!uri) return 0;
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
    } else if (strncmp(p, "file:", 5) == 0) {
        p += 5;
    } else {
        return 0;
    }
#ifdef _WIN32
    if (p[0] == '/' && p[1] && p[2] == ':') p++;   /* /C:/... */
#endif
    for (; *p && k + 1 < n; p++) {
        if (*p == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            out[k++] = (char)strtol(hex, NULL, 16);
            p += 2;
        } else {
            out[k++] = *p;
        }
    }
    while (k > 1 && (out[k - 1] == '/' || out[k - 1] == '\\')) k--;
    out[k] = 0;
    return 1;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    char dir[4096], err[2048];
    c2 *c;
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    c = (c2 *)calloc(1, sizeof(c2));
    if (!c) return NULL;
    c->cb = *functions;
    snprintf(c->name, sizeof c->name, "%s", instanceName ? instanceName : "");
    if (fmuType != fmi2CoSimulation) {
        host_log(c, CT_ERROR, "logStatusError", "fmi2Instantiate: this container is a co-simulation FMU only");
    } else if (!uri_to_path(fmuResourceLocation, dir, sizeof dir)) {
        char msg[4200];
        snprintf(msg, sizeof msg, "fmi2Instantiate: fmuResourceLocation '%s' is not a file URI (file:///...)",
                 fmuResourceLocation ? fmuResourceLocation : "(null)");
        host_log(c, CT_ERROR, "logStatusError", msg);
    } else {
        c->ct = ct_new(dir, c->name, fmuGUID, host_log, c, loggingOn, err, sizeof err);
        if (c->ct) return c;
    }
    free(c);
    return NULL;
}

void fmi2FreeInstance(fmi2Component comp)
{
    c2 *c = (c2 *)comp;
    if (!c) return;
    ct_free(c->ct);
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String cats[])
{
    (void)c; (void)loggingOn; (void)n; (void)cats;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop)
{
    c2 *c = (c2 *)comp;
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    return (fmi2Status)ct_enter_init(c->ct, "fmi2SetupExperiment", start);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    return (fmi2Status)ct_enter_init(((c2 *)comp)->ct, "fmi2EnterInitializationMode", NAN);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    return (fmi2Status)ct_exit_init(((c2 *)comp)->ct, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component comp) { return (fmi2Status)ct_terminate(((c2 *)comp)->ct, "fmi2Terminate"); }
fmi2Status fmi2Reset(fmi2Component comp) { return (fmi2Status)ct_reset(((c2 *)comp)->ct, "fmi2Reset"); }

#define VALUES(N) double stackbuf[64]; double *buf = (N) <= 64 ? stackbuf : (double *)malloc((N) * sizeof(double)); \
    if (!buf) return fmi2Error
#define DONE(N) if (buf != stackbuf) free(buf)

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    return (fmi2Status)ct_get(((c2 *)comp)->ct, "fmi2GetReal", vr, n, 'r', value);
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer value[])
{
    size_t k;
    int st;
    VALUES(n);
    st = ct_get(((c2 *)comp)->ct, "fmi2GetInteger", vr, n, 'i', buf);
    for (k = 0; k < n && st <= CT_WARNING; k++) value[k] = (fmi2Integer)buf[k];
    DONE(n);
    return (fmi2Status)st;
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[])
{
    size_t k;
    int st;
    VALUES(n);
    st = ct_get(((c2 *)comp)->ct, "fmi2GetBoolean", vr, n, 'b', buf);
    for (k = 0; k < n && st <= CT_WARNING; k++) value[k] = buf[k] != 0.0;
    DONE(n);
    return (fmi2Status)st;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String value[])
{
    (void)value;
    return (fmi2Status)ct_get(((c2 *)comp)->ct, "fmi2GetString", vr, n, 's', NULL);
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    return (fmi2Status)ct_set(((c2 *)comp)->ct, "fmi2SetReal", vr, n, 'r', value);
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[])
{
    size_t k;
    int st;
    VALUES(n);
    for (k = 0; k < n; k++) buf[k] = value[k];
    st = ct_set(((c2 *)comp)->ct, "fmi2SetInteger", vr, n, 'i', buf);
    DONE(n);
    return (fmi2Status)st;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[])
{
    size_t k;
    int st;
    VALUES(n);
    for (k = 0; k < n; k++) buf[k] = value[k] ? 1.0 : 0.0;
    st = ct_set(((c2 *)comp)->ct, "fmi2SetBoolean", vr, n, 'b', buf);
    DONE(n);
    return (fmi2Status)st;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String value[])
{
    (void)value;
    return (fmi2Status)ct_set(((c2 *)comp)->ct, "fmi2SetString", vr, n, 's', NULL);
}

static fmi2Status unsupported(fmi2Component comp, const char *call)
{
    c2 *c = (c2 *)comp;
    char msg[256];
    snprintf(msg, sizeof msg, "%s: not supported by this container", call);
    host_log(c, CT_ERROR, "logStatusError", msg);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    return (fmi2Status)ct_get_state(((c2 *)c)->ct, "fmi2GetFMUstate", (void **)s);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    return (fmi2Status)ct_set_state(((c2 *)c)->ct, "fmi2SetFMUstate", (void *)s);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    ct_free_state(((c2 *)c)->ct, (void **)s);
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{
    return (fmi2Status)ct_serialized_size(((c2 *)c)->ct, "fmi2SerializedFMUstateSize", (void *)s, n);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    return (fmi2Status)ct_serialize(((c2 *)c)->ct, "fmi2SerializeFMUstate", (void *)s, (unsigned char *)b, n);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{
    return (fmi2Status)ct_deserialize(((c2 *)c)->ct, "fmi2DeSerializeFMUstate", (const unsigned char *)b, n,
                                      (void **)s);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)n; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)n; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    int terminated = 0;
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)ct_do_step(((c2 *)comp)->ct, "fmi2DoStep", t, h, &terminated);
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value)
{
    if (s != fmi2LastSuccessfulTime) return unsupported(comp, "fmi2GetRealStatus");
    *value = ct_last_time(((c2 *)comp)->ct);
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (s != fmi2Terminated) return unsupported(comp, "fmi2GetBooleanStatus");
    *value = ct_terminated(((c2 *)comp)->ct) ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}
