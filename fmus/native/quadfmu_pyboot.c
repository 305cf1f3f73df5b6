/* quadfmu_pyboot.c: the FMI 2.0 binary of every quadfmu FMU (Linux).
 *
 * `quadfmu build` compiles this file into binaries/linux64/<modelIdentifier>.so
 * and moves pythonfmu's own binary next to it as libpythonfmu-export.so.  The
 * wrapper exists because pythonfmu's binary does not link libpython: a host
 * that is not a Python process fails to load it (undefined symbol
 * _Py_NoneStruct), and the interpreter it starts would not find numpy.
 *
 * On the first fmi2Instantiate the wrapper
 *   1. unless an interpreter is running (a Python host such as fmpy), sets
 *      PYTHONHOME and PYTHONPATH to the values baked in at build time, only
 *      where the environment does not set them already;
 *   2. unless libpython is visible globally already (Py_IsInitialized found
 *      by dlsym(RTLD_DEFAULT)), loads it with RTLD_GLOBAL, so that extension
 *      modules such as numpy's, which do not link libpython, resolve its symbols;
 * then loads libpythonfmu-export.so from its own folder and forwards every
 * FMI call to it.
 *
 * Exit: pythonfmu 0.7.0 releases its interpreter state twice at process exit
 * (a function-local static shared_ptr destroyed by the exit handlers, then
 * reset again by its __attribute__((destructor))), a use-after-free that
 * corrupted the heap in a C host ("free(): corrupted unsorted chunks").  After
 * the first instantiation the wrapper registers an atexit handler, which runs
 * before that static's destructor, and calls pythonfmu's exported
 * finalizePythonInterpreter() once while everything is alive; the two later
 * releases then find an empty pointer.
 *
 * Statuses: pythonfmu 0.7.0 ignores what the Python side returns from
 * exit_initialization_mode (fmi2OK) and reports a do_step returning False as
 * fmi2Discard.  The project's adapters never raise (an exception becomes
 * fmi2Fatal, after which pythonfmu can crash the host); they log the problem
 * with fmi2Error instead.  The wrapper interposes on the logger callback,
 * counts the fmi2Error/fmi2Fatal messages of each instance, and turns an
 * fmi2OK from exitInitializationMode and an fmi2Discard from doStep into
 * fmi2Error when the instance has logged an error, so a host gets the error
 * status the FMI standard asks for, with the message in its log.
 *
 * Build-time macros (string literals): QUADFMU_LIBPYTHON (absolute path),
 * QUADFMU_LIBPYTHON_SONAME, QUADFMU_PYTHONHOME, QUADFMU_PYTHONPATH.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef QUADFMU_LIBPYTHON
#error "QUADFMU_LIBPYTHON must be defined"
#endif

#define CORE_NAME "libpythonfmu-export.so"

/* ---- forwarded functions ------------------------------------------------ */
#define FMI2_FUNCS(X) \
    X(SetDebugLogging) X(Instantiate) X(FreeInstance) X(SetupExperiment) \
    X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate) X(Reset) \
    X(GetReal) X(GetInteger) X(GetBoolean) X(GetString) \
    X(SetReal) X(SetInteger) X(SetBoolean) X(SetString) \
    X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize) \
    X(SerializeFMUstate) X(DeSerializeFMUstate) X(GetDirectionalDerivative) \
    X(SetRealInputDerivatives) X(GetRealOutputDerivatives) X(DoStep) X(CancelStep) \
    X(GetStatus) X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus)

static struct {
#define X(name) fmi2##name##TYPE *name;
    FMI2_FUNCS(X)
#undef X
} core;

static pthread_once_t boot_once = PTHREAD_ONCE_INIT;
static char boot_error[2048];
static void *core_handle;
static pthread_once_t exit_once = PTHREAD_ONCE_INIT;

static void release_python(void)
{
    void (*finalize)(void) = (void (*)(void))dlsym(core_handle, "finalizePythonInterpreter");
    if (finalize) finalize();
}

static void register_exit(void) { atexit(release_python); }

static void boot(void)
{
    Dl_info self;
    char path[4096];
    void *h;

    int (*is_initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (is_initialized == NULL || !is_initialized()) {
        /* no running interpreter: pythonfmu will start one, with the build's paths */
        setenv("PYTHONHOME", QUADFMU_PYTHONHOME, 0);
        setenv("PYTHONPATH", QUADFMU_PYTHONPATH, 0);
    }
    if (is_initialized == NULL) {
        /* libpython not loaded globally (not a Python process): load the build's */
        h = dlopen(QUADFMU_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL);
        if (h == NULL)
            h = dlopen(QUADFMU_LIBPYTHON_SONAME, RTLD_NOW | RTLD_GLOBAL);
        if (h == NULL) {
            snprintf(boot_error, sizeof boot_error,
                     "quadfmu: cannot load libpython (%s, or %s on the library path): %s",
                     QUADFMU_LIBPYTHON, QUADFMU_LIBPYTHON_SONAME, dlerror());
            return;
        }
    }
    if (!dladdr((void *)&boot, &self) || self.dli_fname == NULL) {
        snprintf(boot_error, sizeof boot_error, "quadfmu: cannot locate the FMU binary");
        return;
    }
    snprintf(path, sizeof path, "%s", self.dli_fname);
    char *slash = strrchr(path, '/');
    if (slash) slash[1] = '\0'; else path[0] = '\0';
    strncat(path, CORE_NAME, sizeof path - strlen(path) - 1);
    h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (h == NULL) {
        snprintf(boot_error, sizeof boot_error, "quadfmu: cannot load %s: %s", path, dlerror());
        return;
    }
    core_handle = h;
#define X(name) core.name = (fmi2##name##TYPE *)dlsym(h, "fmi2" #name);
    FMI2_FUNCS(X)
#undef X
    if (core.Instantiate == NULL)
        snprintf(boot_error, sizeof boot_error, "quadfmu: %s has no fmi2Instantiate", path);
}

/* ---- per-instance error bookkeeping (logger interposer) ---------------------- */
typedef struct {
    fmi2CallbackFunctions host;   /* the host's callbacks, copied */
    fmi2CallbackFunctions mine;   /* what pythonfmu gets: our logger, environment = this record */
    fmi2Component component;
    int errors;                   /* messages logged with fmi2Error or fmi2Fatal */
} instance_t;

#define MAX_INSTANCES 4096
static instance_t *instances[MAX_INSTANCES];
static int n_instances;
static pthread_mutex_t instances_lock = PTHREAD_MUTEX_INITIALIZER;

static void interposed_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                              fmi2String category, fmi2String message, ...)
{
    /* pythonfmu passes each message as the format string itself, with no
     * arguments: forward it unchanged, exactly as the host would get it */
    instance_t *r = (instance_t *)env;
    if (status == fmi2Error || status == fmi2Fatal) r->errors++;
    if (r->host.logger != NULL)
        r->host.logger(r->host.componentEnvironment, name, status, category, message);
}

static instance_t *find_instance(fmi2Component c)
{
    instance_t *r = NULL;
    pthread_mutex_lock(&instances_lock);
    for (int i = 0; i < n_instances; i++)
        if (instances[i]->component == c) { r = instances[i]; break; }
    pthread_mutex_unlock(&instances_lock);
    return r;
}

static fmi2Status upgraded(fmi2Component c, fmi2Status st, fmi2Status from)
{
    if (st != from) return st;
    instance_t *r = find_instance(c);
    return (r != NULL && r->errors > 0) ? fmi2Error : st;
}

/* ---- exported FMI functions ------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    pthread_once(&boot_once, boot);
    if (boot_error[0]) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal",
                              strchr(boot_error, '%') ? "%s" : boot_error, boot_error);
        return NULL;
    }
    instance_t *r = NULL;
    if (functions != NULL && n_instances < MAX_INSTANCES) {
        r = (instance_t *)calloc(1, sizeof *r);
    }
    if (r != NULL) {
        r->host = *functions;
        r->mine = *functions;
        r->mine.logger = interposed_logger;
        r->mine.componentEnvironment = r;
        functions = &r->mine;
    }
    fmi2Component c = core.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions,
                                       visible, loggingOn);
    if (c) pthread_once(&exit_once, register_exit);  /* after pythonfmu created its static */
    if (r != NULL) {
        if (c == NULL) {
            free(r);   /* pythonfmu logs nothing through it after a failed instantiate */
        } else {
            r->component = c;
            pthread_mutex_lock(&instances_lock);
            if (n_instances < MAX_INSTANCES) instances[n_instances++] = r;
            pthread_mutex_unlock(&instances_lock);
        }
    }
    return c;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (core.FreeInstance) core.FreeInstance(c);
    pthread_mutex_lock(&instances_lock);
    for (int i = 0; i < n_instances; i++) {
        if (instances[i]->component == c) {
            free(instances[i]);
            instances[i] = instances[--n_instances];
            break;
        }
    }
    pthread_mutex_unlock(&instances_lock);
}

/* before a successful fmi2Instantiate the core may be missing: fmi2Error, not a crash */
#define FORWARD(name, ...) \
    if (core.name == NULL) return fmi2Error; \
    return core.name(c, __VA_ARGS__);
#define FORWARD0(name) \
    if (core.name == NULL) return fmi2Error; \
    return core.name(c);

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{ FORWARD(SetDebugLogging, loggingOn, nCategories, categories) }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{ FORWARD(SetupExperiment, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime) }

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { FORWARD0(EnterInitializationMode) }
fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    if (core.ExitInitializationMode == NULL) return fmi2Error;
    return upgraded(c, core.ExitInitializationMode(c), fmi2OK);
}
fmi2Status fmi2Terminate(fmi2Component c) { FORWARD0(Terminate) }
fmi2Status fmi2Reset(fmi2Component c) { FORWARD0(Reset) }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{ FORWARD(GetReal, vr, nvr, value) }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{ FORWARD(GetInteger, vr, nvr, value) }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{ FORWARD(GetBoolean, vr, nvr, value) }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{ FORWARD(GetString, vr, nvr, value) }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{ FORWARD(SetReal, vr, nvr, value) }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{ FORWARD(SetInteger, vr, nvr, value) }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{ FORWARD(SetBoolean, vr, nvr, value) }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{ FORWARD(SetString, vr, nvr, value) }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) { FORWARD(GetFMUstate, FMUstate) }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) { FORWARD(SetFMUstate, FMUstate) }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) { FORWARD(FreeFMUstate, FMUstate) }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{ FORWARD(SerializedFMUstateSize, FMUstate, size) }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{ FORWARD(SerializeFMUstate, FMUstate, serializedState, size) }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{ FORWARD(DeSerializeFMUstate, serializedState, size, FMUstate) }

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{ FORWARD(GetDirectionalDerivative, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown) }

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{ FORWARD(SetRealInputDerivatives, vr, nvr, order, value) }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{ FORWARD(GetRealOutputDerivatives, vr, nvr, order, value) }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    if (core.DoStep == NULL) return fmi2Error;
    return upgraded(c, core.DoStep(c, currentCommunicationPoint, communicationStepSize,
                                   noSetFMUStatePriorToCurrentPoint), fmi2Discard);
}
fmi2Status fmi2CancelStep(fmi2Component c) { FORWARD0(CancelStep) }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{ FORWARD(GetStatus, s, value) }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{ FORWARD(GetRealStatus, s, value) }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{ FORWARD(GetIntegerStatus, s, value) }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{ FORWARD(GetBooleanStatus, s, value) }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{ FORWARD(GetStringStatus, s, value) }
