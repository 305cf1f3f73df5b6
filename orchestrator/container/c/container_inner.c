/* container_inner.c: one inner FMU instance of a container: its binary loaded (dlopen /
 * LoadLibrary), its functions looked up, instantiated, initialised as the orchestrator does it
 * (FMI 2.0: instantiate, setupExperiment(start), enterInitializationMode, start values,
 * exitInitializationMode; FMI 3.0: instantiateCoSimulation, enterInitializationMode(start), start
 * values, exitInitializationMode), and freed. */
#if !defined(_WIN32) && !defined(_GNU_SOURCE)
#define _GNU_SOURCE   /* RTLD_DEEPBIND where the C library has it */
#endif
#include "container_inner.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#define CT_LIB_EXT ".dll"
#define CT_SEP "\\"
static void *lib_open(const char *path) { return (void *)LoadLibraryExA(path, NULL, LOAD_WITH_ALTERED_SEARCH_PATH); }
static void *lib_sym(void *h, const char *name) { return (void *)GetProcAddress((HMODULE)h, name); }
static void lib_close(void *h) { FreeLibrary((HMODULE)h); }
static const char *lib_error(void) { return "LoadLibrary failed"; }
#else
#include <dlfcn.h>
#define CT_SEP "/"
#ifdef __APPLE__
#define CT_LIB_EXT ".dylib"
#else
#define CT_LIB_EXT ".so"
#endif
/* RTLD_DEEPBIND (glibc): an inner FMU's calls of its own fmi2* / fmi3* functions stay in it even
 * when a host loaded the container with RTLD_GLOBAL (the container exports the same names) */
#ifdef RTLD_DEEPBIND
#define CT_DLFLAGS (RTLD_NOW | RTLD_LOCAL | RTLD_DEEPBIND)
#else
#define CT_DLFLAGS (RTLD_NOW | RTLD_LOCAL)
#endif
static void *lib_open(const char *path) { return dlopen(path, CT_DLFLAGS); }
static void *lib_sym(void *h, const char *name) { return dlsym(h, name); }
static void lib_close(void *h) { dlclose(h); }
static const char *lib_error(void) { const char *e = dlerror(); return e ? e : "unknown error"; }
#endif

#if defined(_WIN32)
#define CT_PLATFORM2 "win64"
#define CT_PLATFORM3 "x86_64-windows"
#elif defined(__APPLE__)
#define CT_PLATFORM2 "darwin64"
#if defined(__aarch64__)
#define CT_PLATFORM3 "aarch64-darwin"
#else
#define CT_PLATFORM3 "x86_64-darwin"
#endif
#else
#define CT_PLATFORM2 "linux64"
#if defined(__aarch64__)
#define CT_PLATFORM3 "aarch64-linux"
#else
#define CT_PLATFORM3 "x86_64-linux"
#endif
#endif

/* ------------------------------------------------------------------ loggers of the inner instances */

static void inner_message(ct_inner *in, int status, const char *category, const char *msg)
{
    snprintf(in->last_message, sizeof in->last_message, "%s", msg ? msg : "");
    if (status >= CT_ERROR) in->n_errors++;
    if (in->ct->log && (in->ct->logging_on || status >= CT_WARNING)) {
        char buf[2048];
        snprintf(buf, sizeof buf, "inner instance %s: %s%s%s", in->name, category ? category : "",
                 category && *category ? ": " : "", msg ? msg : "");
        in->ct->log(in->ct->env, status, status >= CT_ERROR ? "logStatusError" :
                    status >= CT_WARNING ? "logStatusWarning" : "logEvents", buf);
    }
}

static void logger2(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                    fmi2String message, ...)
{
    char buf[1024];
    va_list ap;
    (void)instance;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message ? message : "", ap);
    va_end(ap);
    inner_message((ct_inner *)env, (int)status, category, buf);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    inner_message((ct_inner *)env, (int)status, category, message);
}

/* ------------------------------------------------------------------ loading */

#define SYM(field, type, fname)                                                                    \
    do {                                                                                           \
        void *sym_ = lib_sym(in->lib, fname);                                                      \
        memcpy(&in->field, &sym_, sizeof sym_); /* object to function pointer, as POSIX allows */  \
        if (!in->field && required) {                                                              \
            snprintf(err, n, "inner instance %s: %s has no function %s", in->name, path, fname);   \
            return 0;                                                                              \
        }                                                                                          \
    } while (0)

static int load2(ct_inner *in, const char *path, char *err, size_t n)
{
    int required = 1;
    SYM(instantiate2, fmi2InstantiateTYPE, "fmi2Instantiate");
    SYM(free2, fmi2FreeInstanceTYPE, "fmi2FreeInstance");
    SYM(setup2, fmi2SetupExperimentTYPE, "fmi2SetupExperiment");
    SYM(enter_init2, fmi2EnterInitializationModeTYPE, "fmi2EnterInitializationMode");
    SYM(exit_init2, fmi2ExitInitializationModeTYPE, "fmi2ExitInitializationMode");
    SYM(terminate2, fmi2TerminateTYPE, "fmi2Terminate");
    SYM(set_real2, fmi2SetRealTYPE, "fmi2SetReal");
    SYM(set_int2, fmi2SetIntegerTYPE, "fmi2SetInteger");
    SYM(set_bool2, fmi2SetBooleanTYPE, "fmi2SetBoolean");
    SYM(get_real2, fmi2GetRealTYPE, "fmi2GetReal");
    SYM(get_int2, fmi2GetIntegerTYPE, "fmi2GetInteger");
    SYM(get_bool2, fmi2GetBooleanTYPE, "fmi2GetBoolean");
    SYM(do_step2, fmi2DoStepTYPE, "fmi2DoStep");
    required = 0;
    SYM(get_bool_status2, fmi2GetBooleanStatusTYPE, "fmi2GetBooleanStatus");
    SYM(get_real_status2, fmi2GetRealStatusTYPE, "fmi2GetRealStatus");
    SYM(get_state2, fmi2GetFMUstateTYPE, "fmi2GetFMUstate");
    SYM(set_state2, fmi2SetFMUstateTYPE, "fmi2SetFMUstate");
    SYM(free_state2, fmi2FreeFMUstateTYPE, "fmi2FreeFMUstate");
    SYM(state_size2, fmi2SerializedFMUstateSizeTYPE, "fmi2SerializedFMUstateSize");
    SYM(serialize2, fmi2SerializeFMUstateTYPE, "fmi2SerializeFMUstate");
    SYM(deserialize2, fmi2DeSerializeFMUstateTYPE, "fmi2DeSerializeFMUstate");
    return 1;
}

static int load3(ct_inner *in, const char *path, char *err, size_t n)
{
    int required = 1;
    SYM(instantiate3, fmi3InstantiateCoSimulationTYPE, "fmi3InstantiateCoSimulation");
    SYM(free3, fmi3FreeInstanceTYPE, "fmi3FreeInstance");
    SYM(enter_init3, fmi3EnterInitializationModeTYPE, "fmi3EnterInitializationMode");
    SYM(exit_init3, fmi3ExitInitializationModeTYPE, "fmi3ExitInitializationMode");
    SYM(terminate3, fmi3TerminateTYPE, "fmi3Terminate");
    SYM(set_f64, fmi3SetFloat64TYPE, "fmi3SetFloat64");
    SYM(get_f64, fmi3GetFloat64TYPE, "fmi3GetFloat64");
    SYM(do_step3, fmi3DoStepTYPE, "fmi3DoStep");
    required = 0;
    SYM(set_f32, fmi3SetFloat32TYPE, "fmi3SetFloat32");
    SYM(set_i8, fmi3SetInt8TYPE, "fmi3SetInt8");
    SYM(set_u8, fmi3SetUInt8TYPE, "fmi3SetUInt8");
    SYM(set_i16, fmi3SetInt16TYPE, "fmi3SetInt16");
    SYM(set_u16, fmi3SetUInt16TYPE, "fmi3SetUInt16");
    SYM(set_i32, fmi3SetInt32TYPE, "fmi3SetInt32");
    SYM(set_i64, fmi3SetInt64TYPE, "fmi3SetInt64");
    SYM(set_b3, fmi3SetBooleanTYPE, "fmi3SetBoolean");
    SYM(get_f32, fmi3GetFloat32TYPE, "fmi3GetFloat32");
    SYM(get_i8, fmi3GetInt8TYPE, "fmi3GetInt8");
    SYM(get_u8, fmi3GetUInt8TYPE, "fmi3GetUInt8");
    SYM(get_i16, fmi3GetInt16TYPE, "fmi3GetInt16");
    SYM(get_u16, fmi3GetUInt16TYPE, "fmi3GetUInt16");
    SYM(get_i32, fmi3GetInt32TYPE, "fmi3GetInt32");
    SYM(get_i64, fmi3GetInt64TYPE, "fmi3GetInt64");
    SYM(get_b3, fmi3GetBooleanTYPE, "fmi3GetBoolean");
    SYM(get_state3, fmi3GetFMUStateTYPE, "fmi3GetFMUState");
    SYM(set_state3, fmi3SetFMUStateTYPE, "fmi3SetFMUState");
    SYM(free_state3, fmi3FreeFMUStateTYPE, "fmi3FreeFMUState");
    SYM(state_size3, fmi3SerializedFMUStateSizeTYPE, "fmi3SerializedFMUStateSize");
    SYM(serialize3, fmi3SerializeFMUStateTYPE, "fmi3SerializeFMUState");
    SYM(deserialize3, fmi3DeserializeFMUStateTYPE, "fmi3DeserializeFMUState");
    return 1;
}

int ct_inner_load(ct_inner *in, char *err, size_t n)
{
    char path[4096];
    snprintf(path, sizeof path, "%s" CT_SEP "%s" CT_SEP "binaries" CT_SEP "%s" CT_SEP "%s" CT_LIB_EXT,
             in->ct->resources, in->dir, in->fmi == 3 ? CT_PLATFORM3 : CT_PLATFORM2, in->model_identifier);
    in->lib = lib_open(path);
    if (!in->lib) {
        snprintf(err, n, "inner instance %s: cannot load %s: %s (an FMU without a binary for this platform "
                 "cannot be nested)", in->name, path, lib_error());
        return 0;
    }
    return in->fmi == 3 ? load3(in, path, err, n) : load2(in, path, err, n);
}

int ct_inner_instantiate(ct_inner *in, char *err, size_t n)
{
    char res[4200];
    int logging = 1;
    if (in->fmi == 3) {
        snprintf(res, sizeof res, "%s" CT_SEP "%s" CT_SEP "resources" CT_SEP, in->ct->resources, in->dir);
        in->comp = in->instantiate3(in->name, in->token, res, fmi3False, logging, fmi3False, fmi3False, NULL, 0,
                                    in, logger3, NULL);
    } else {
        const char *r = in->ct->resources;
        snprintf(res, sizeof res, "file://%s%s/%s/resources", r[0] == '/' ? "" : "/", r, in->dir);
#ifdef _WIN32
        { char *c; for (c = res; *c; c++) if (*c == '\\') *c = '/'; }
#endif
        in->cb2.logger = logger2;
        in->cb2.allocateMemory = calloc;
        in->cb2.freeMemory = free;
        in->cb2.stepFinished = NULL;
        in->cb2.componentEnvironment = in;
        in->comp = in->instantiate2(in->name, fmi2CoSimulation, in->token, res, &in->cb2, fmi2False, logging);
    }
    if (!in->comp) {
        snprintf(err, n, "inner instance %s: %s failed%s%s", in->name,
                 in->fmi == 3 ? "fmi3InstantiateCoSimulation" : "fmi2Instantiate",
                 in->last_message[0] ? ": " : "", in->last_message);
        return 0;
    }
    in->instantiated = 1;
    return 1;
}

/* ------------------------------------------------------------------ values */

static int fail(ct_inner *in, int st, const char *call, const char *what)
{
    if (st >= CT_FATAL) in->fatal = 1;
    ct_fail(in->ct, "%sinner instance %s: %s returned %s%s%s", what, in->name, call,
            st == CT_DISCARD ? "Discard" : st == CT_ERROR ? "Error" : st >= CT_FATAL ? "Fatal" : "Warning",
            in->last_message[0] ? ": " : "", in->last_message);
    return st;
}

#define SET3(fn, ctype, name)                                                                      \
    do {                                                                                           \
        ctype v = (ctype)x->value;                                                                 \
        if (!in->fn) return fail(in, CT_ERROR, name, "");                                          \
        st = (int)in->fn((fmi3Instance)in->comp, &vr, 1, &v, 1);                                   \
        call = name;                                                                               \
    } while (0)

int ct_inner_set(ct_inner *in, const ct_var *x, const char *outer)
{
    fmi2ValueReference vr = x->inner_vr;
    const char *call = "";
    const char *t = x->inner_type;
    int st;
    char what[512];
    if (in->fmi == 3) {
        if (!strcmp(t, "Float64") || !strcmp(t, "Real")) {
            fmi3Float64 v = x->value;
            st = (int)in->set_f64((fmi3Instance)in->comp, &vr, 1, &v, 1);
            call = "fmi3SetFloat64";
        } else if (!strcmp(t, "Float32")) SET3(set_f32, fmi3Float32, "fmi3SetFloat32");
        else if (!strcmp(t, "Int8")) SET3(set_i8, fmi3Int8, "fmi3SetInt8");
        else if (!strcmp(t, "UInt8")) SET3(set_u8, fmi3UInt8, "fmi3SetUInt8");
        else if (!strcmp(t, "Int16")) SET3(set_i16, fmi3Int16, "fmi3SetInt16");
        else if (!strcmp(t, "UInt16")) SET3(set_u16, fmi3UInt16, "fmi3SetUInt16");
        else if (!strcmp(t, "Int32")) SET3(set_i32, fmi3Int32, "fmi3SetInt32");
        else if (!strcmp(t, "Enumeration") || !strcmp(t, "Int64")) SET3(set_i64, fmi3Int64, "fmi3SetInt64");
        else if (!strcmp(t, "Boolean")) {
            fmi3Boolean v = x->value != 0.0;
            if (!in->set_b3) return fail(in, CT_ERROR, "fmi3SetBoolean", "");
            st = (int)in->set_b3((fmi3Instance)in->comp, &vr, 1, &v, 1);
            call = "fmi3SetBoolean";
        } else {
            ct_fail(in->ct, "%s: inner instance %s: type %s cannot be set", outer, in->name, t);
            return CT_ERROR;
        }
    } else if (x->type == 'r') {
        fmi2Real v = x->value;
        st = (int)in->set_real2(in->comp, &vr, 1, &v);
        call = "fmi2SetReal";
    } else if (x->type == 'b') {
        fmi2Boolean v = x->value != 0.0;
        st = (int)in->set_bool2(in->comp, &vr, 1, &v);
        call = "fmi2SetBoolean";
    } else {
        fmi2Integer v = (fmi2Integer)x->value;
        st = (int)in->set_int2(in->comp, &vr, 1, &v);
        call = "fmi2SetInteger";
    }
    if (st > CT_WARNING) {
        snprintf(what, sizeof what, "%s: %s: ", outer, x->name);
        return fail(in, st, call, what);
    }
    return CT_OK;
}

/* the recorded outputs after initialisation: the outputs until the instance's first row */
static int first_outputs(ct_inner *in)
{
    int k;
    ct_container *ct = in->ct;
    for (k = 0; k < ct->n_vars; k++) {
        const ct_var *x = &ct->vars[k];
        fmi2ValueReference vr = x->inner_vr;
        int st;
        if (x->kind != 'o' || &ct->inner[x->inst] != in) continue;
        if (in->fmi == 3) {
            const char *t = x->inner_type;
            if (!strcmp(t, "Float64") && in->get_f64) {
                st = (int)in->get_f64((fmi3Instance)in->comp, &vr, 1, &in->cur[x->col], 1);
            } else if (!strcmp(t, "Float32") && in->get_f32) {
                fmi3Float32 v = 0; st = (int)in->get_f32((fmi3Instance)in->comp, &vr, 1, &v, 1); in->cur[x->col] = v;
            } else if (!strcmp(t, "Int32") && in->get_i32) {
                fmi3Int32 v = 0; st = (int)in->get_i32((fmi3Instance)in->comp, &vr, 1, &v, 1); in->cur[x->col] = v;
            } else if ((!strcmp(t, "Int64") || !strcmp(t, "Enumeration")) && in->get_i64) {
                fmi3Int64 v = 0; st = (int)in->get_i64((fmi3Instance)in->comp, &vr, 1, &v, 1); in->cur[x->col] = (double)v;
            } else if (!strcmp(t, "Boolean") && in->get_b3) {
                fmi3Boolean v = 0; st = (int)in->get_b3((fmi3Instance)in->comp, &vr, 1, &v, 1); in->cur[x->col] = v;
            } else {
                continue;   /* the executor's first row gives it */
            }
        } else if (x->type == 'r') {
            st = (int)in->get_real2(in->comp, &vr, 1, &in->cur[x->col]);
        } else if (x->type == 'b') {
            fmi2Boolean v = 0; st = (int)in->get_bool2(in->comp, &vr, 1, &v); in->cur[x->col] = v;
        } else {
            fmi2Integer v = 0; st = (int)in->get_int2(in->comp, &vr, 1, &v); in->cur[x->col] = v;
        }
        if (st > CT_WARNING)
            return fail(in, st, in->fmi == 3 ? "fmi3Get" : "fmi2Get", "after initialisation: ");
    }
    return CT_OK;
}

static int apply_values(ct_inner *in, const ct_var *vars, int n, const char *outer)
{
    int k, st;
    for (k = 0; k < n; k++) {
        const ct_var *x = &vars[k];
        if (&in->ct->inner[x->inst] != in || !x->set || !(x->kind == 'p' || x->kind == 'i' || x->kind == 'n'))
            continue;
        st = ct_inner_set(in, x, outer);
        if (st > CT_WARNING) return st;
    }
    return CT_OK;
}

int ct_inner_initialize(ct_inner *in, double start)
{
    int st;
    const char *call;
    ct_container *ct = in->ct;
    const char *outer = "initialisation";
    if (in->fmi == 3) {
        call = "fmi3EnterInitializationMode";
        st = (int)in->enter_init3((fmi3Instance)in->comp, fmi3False, 0.0, start, fmi3False, 0.0);
    } else {
        call = "fmi2SetupExperiment";
        st = (int)in->setup2(in->comp, fmi2False, 0.0, start, fmi2False, 0.0);
        if (st <= CT_WARNING) {
            call = "fmi2EnterInitializationMode";
            st = (int)in->enter_init2(in->comp);
        }
    }
    if (st > CT_WARNING) return fail(in, st, call, "");
    if ((st = apply_values(in, ct->vars, ct->n_vars, outer)) > CT_WARNING ||
        (st = apply_values(in, ct->init, ct->n_init, outer)) > CT_WARNING)
        return st;
    call = in->fmi == 3 ? "fmi3ExitInitializationMode" : "fmi2ExitInitializationMode";
    st = in->fmi == 3 ? (int)in->exit_init3((fmi3Instance)in->comp) : (int)in->exit_init2(in->comp);
    if (st > CT_WARNING) return fail(in, st, call, "");
    in->initialized = 1;
    if (in->n_errors) {   /* an FMU that logs an error during initialisation but returns OK */
        ct_fail(ct, "inner instance %s: logged an error during initialization: %s", in->name,
                in->last_message);
        return CT_ERROR;
    }
    return first_outputs(in);
}

void ct_inner_free(ct_inner *in)
{
    if (in->instantiated && in->comp && !in->fatal) {
        if (in->fmi == 3) {
            if (in->initialized) in->terminate3((fmi3Instance)in->comp);
            in->free3((fmi3Instance)in->comp);
        } else {
            if (in->initialized) in->terminate2(in->comp);
            in->free2(in->comp);
        }
    }
    in->comp = NULL;
    in->instantiated = 0;
    if (in->lib) lib_close(in->lib);
    in->lib = NULL;
}

/* ------------------------------------------------------------------ FMU states */

static int no_state(ct_inner *in, const char *call)
{
    ct_fail(in->ct, "inner instance %s: its FMU has no %s (canGetAndSetFMUstate / canSerializeFMUstate)",
            in->name, call);
    return CT_ERROR;
}

#define STATE_CALL(f2, name2, f3, name3, args2, args3)                                     \
    do {                                                                                   \
        int st_;                                                                           \
        if (in->fmi == 3) {                                                                \
            if (!in->f3) return no_state(in, name3);                                       \
            st_ = (int)in->f3 args3;                                                       \
            if (st_ > CT_WARNING) return fail(in, st_, name3, "");                         \
        } else {                                                                           \
            if (!in->f2) return no_state(in, name2);                                       \
            st_ = (int)in->f2 args2;                                                       \
            if (st_ > CT_WARNING) return fail(in, st_, name2, "");                         \
        }                                                                                  \
        return CT_OK;                                                                      \
    } while (0)

int ct_inner_get_state(ct_inner *in, void **state)
{
    STATE_CALL(get_state2, "fmi2GetFMUstate", get_state3, "fmi3GetFMUState",
               (in->comp, (fmi2FMUstate *)state), ((fmi3Instance)in->comp, (fmi3FMUState *)state));
}

int ct_inner_set_state(ct_inner *in, void *state)
{
    STATE_CALL(set_state2, "fmi2SetFMUstate", set_state3, "fmi3SetFMUState",
               (in->comp, (fmi2FMUstate)state), ((fmi3Instance)in->comp, (fmi3FMUState)state));
}

void ct_inner_free_state(ct_inner *in, void **state)
{
    if (!*state) return;
    if (in->fmi == 3 && in->free_state3) in->free_state3((fmi3Instance)in->comp, (fmi3FMUState *)state);
    else if (in->fmi == 2 && in->free_state2) in->free_state2(in->comp, (fmi2FMUstate *)state);
    *state = NULL;
}

int ct_inner_state_size(ct_inner *in, void *state, size_t *n)
{
    STATE_CALL(state_size2, "fmi2SerializedFMUstateSize", state_size3, "fmi3SerializedFMUStateSize",
               (in->comp, (fmi2FMUstate)state, n), ((fmi3Instance)in->comp, (fmi3FMUState)state, n));
}

int ct_inner_serialize(ct_inner *in, void *state, unsigned char *buf, size_t n)
{
    STATE_CALL(serialize2, "fmi2SerializeFMUstate", serialize3, "fmi3SerializeFMUState",
               (in->comp, (fmi2FMUstate)state, (fmi2Byte *)buf, n),
               ((fmi3Instance)in->comp, (fmi3FMUState)state, (fmi3Byte *)buf, n));
}

int ct_inner_deserialize(ct_inner *in, const unsigned char *buf, size_t n, void **state)
{
    STATE_CALL(deserialize2, "fmi2DeSerializeFMUstate", deserialize3, "fmi3DeserializeFMUState",
               (in->comp, (const fmi2Byte *)buf, n, (fmi2FMUstate *)state),
               ((fmi3Instance)in->comp, (const fmi3Byte *)buf, n, (fmi3FMUState *)state));
}
