/* quadfmu_pyboot.c: the FMI 2.0 binary of every quadfmu pythonfmu FMU (Linux).
 *
 * `quadfmu build` compiles this file into binaries/linux64/<modelIdentifier>.so
 * and moves pythonfmu's own binary next to it as libpythonfmu-export.so.  The
 * wrapper exists because pythonfmu 0.7.0's binary does not link libpython (a
 * host that is not a Python process fails to load it: undefined symbol
 * _Py_NoneStruct), aborts the host when the interpreter cannot start, shares
 * one module namespace between every FMU of a process, drops error messages
 * and statuses when the host did not enable logging, and checks none of the
 * FMI calling rules.  It forwards every FMI call to pythonfmu's binary and
 * adds:
 *
 * Start-up (first fmi2Instantiate of the process).  Unless an interpreter is
 * running already (a Python host such as fmpy: its interpreter is used):
 *   1. unless libpython is visible globally (Py_IsInitialized found by
 *      dlsym(RTLD_DEFAULT)), loads the build's libpython with RTLD_GLOBAL (the
 *      absolute path baked in at build time, else its soname on the library
 *      path), so that extension modules such as numpy's resolve its symbols;
 *   2. starts it with PyConfig and Py_InitializeFromConfig (the API that
 *      reports failure instead of aborting the process): home = the build's
 *      sys.base_prefix unless PYTHONHOME is set, PYTHONPATH (the build's
 *      site-packages) unless PYTHONPATH is set; the process environment is not
 *      changed; no signal handlers are installed.  The interpreter is never
 *      finalized (a host may load and unload FMUs any number of times).
 * Any failure (no libpython, a different libpython version, a Python that
 * cannot start, e.g. a missing standard library) makes this and every later
 * fmi2Instantiate return NULL with a message saying what is missing.
 *
 * Isolation (every fmi2Instantiate).  resources/quadfmu_boot.py (executed by
 * path, see its docstring) imports the FMU's Python code under a prefix unique
 * to the extraction folder and hands pythonfmu's findClass the adapter class
 * through a per-call entry module; if that fails (e.g. numpy missing)
 * fmi2Instantiate returns NULL with the Python error.  pythonfmu's findClass
 * releases one reference to the entry module's __dict__ that it does not own
 * (PyModule_GetDict returns a borrowed reference): the wrapper adds that
 * reference before the call.
 *
 * Calling rules checked here, once for every FMU (each a message and
 * fmi2Error, or NULL from fmi2Instantiate): fmuType must be fmi2CoSimulation;
 * fmuGUID must be the guid of the FMU's modelDescription.xml; fmi2DoStep's
 * communication step size must be finite and > 0, and its communication point
 * must be the previous one plus its step size (the experiment's start time for
 * the first step; relative tolerance 1e-9 of the time, at most 1e-6 of the
 * step) -- a point going backwards or jumping ahead is rejected.  fmi2Get/Set
 * FMUstate carry the expected time with the state; fmi2Reset forgets it.  A
 * second fmi2FreeInstance, or any call after it, on the freed pointer returns
 * fmi2Error (or nothing) without touching pythonfmu: a magic field cleared at
 * free (as long as the host did not get the freed block back from malloc).
 * The adapter (fmus/quadfmu_slave.py) logs an error for fmi2Set* on an
 * output, on a fixed parameter after fmi2ExitInitializationMode, and after
 * fmi2Terminate, and for fmi2DoStep after fmi2Terminate: fmi2Error here.
 *
 * Statuses and messages.  pythonfmu 0.7.0 ignores what exit_initialization_mode
 * returns (fmi2OK), reports a do_step returning False as fmi2Discard, and
 * sends messages to the host only when the host enabled logging.  The wrapper
 * instantiates pythonfmu with logging always on, receives every message
 * through its own logger, counts the fmi2Error/fmi2Fatal ones per instance
 * and returns fmi2Error from any call during which one was logged; after an
 * error every fmi2DoStep returns fmi2Error (the FMI error state) until
 * fmi2Reset.  To the host it forwards error and fatal messages always, the
 * others when the host enabled logging (fmi2SetDebugLogging categories
 * respected).
 *
 * Fast paths (fmi2SetReal, fmi2GetReal, fmi2DoStep).  pythonfmu 0.7.0 answers
 * each call by building a list of value references (and one of values) with
 * Py_BuildValue, calling the instance's set_real / get_real / do_step by name
 * and building three strings to check its log queue: about 3 us per call for 16
 * values, several times the Python work itself.  quadfmu_boot.py hands
 * pythonfmu's findClass a recorder of the instance it creates (at
 * fmi2Instantiate and at every fmi2Reset); the wrapper keeps that instance, its
 * __dict__, its bound do_step, its log queue and its _quadfmu_plan method
 * (quadfmu_slave.ModelSlave).  fmi2DoStep calls the bound do_step with the two
 * floats, forwards the messages it queued as pythonfmu does (same statuses,
 * categories, order) and keeps what pythonfmu's fmi2DoStep keeps (the last
 * successful time and the wish to terminate, answered by fmi2GetRealStatus /
 * fmi2GetBooleanStatus once a step went this way); an exception escaping
 * do_step is pythonfmu's fatal message and fmi2Fatal.  For each distinct array of value references (up
 * to NPLANS per direction and instance) it asks _quadfmu_plan once which plain
 * attributes those references are (None for a class that is not a ModelSlave
 * or overrides get_real / set_real); then fmi2SetReal stores PyFloat_FromDouble
 * of each value in the instance's __dict__ and fmi2GetReal reads them with
 * PyFloat_AsDouble: what ModelSlave.set_real / get_real do (the same objects,
 * the same float() conversion), without pythonfmu.  Anything else goes to
 * pythonfmu unchanged: a reference _quadfmu_plan does not name (an Integer, an
 * unknown one, an adapter overriding get_real / set_real, a class that is not a
 * ModelSlave), a value that is not a float (PyFloat_AsDouble fails: pythonfmu
 * then raises its own error), an instance after an error was logged (until
 * fmi2Reset or a state without errors) or after a fatal one (for good), and
 * every instance when the environment variable QUADFMU_PYBOOT_REFERENCE is set
 * to a non-empty value other than 0 at fmi2Instantiate (the reference path,
 * tests/orchestrator/test_fast_paths.py compares the two).
 *
 * Exit: pythonfmu 0.7.0 releases its static interpreter-state pointer twice at
 * process exit (a function-local static shared_ptr destroyed by the exit
 * handlers, then reset again by its __attribute__((destructor))), a
 * use-after-free that corrupted the heap in a C host.  After the first
 * instantiation the wrapper registers an atexit handler, which runs before
 * that static's destructor, and calls pythonfmu's exported
 * finalizePythonInterpreter() once; the later releases find an empty pointer.
 *
 * Build-time macros (string literals): QUADFMU_LIBPYTHON (absolute path),
 * QUADFMU_LIBPYTHON_SONAME, QUADFMU_PYTHONHOME, QUADFMU_PYTHONPATH.  Python.h
 * is the building interpreter's: its PyConfig/PyStatus layout is used only
 * with that interpreter's libpython (checked by version); every other Python
 * function called is in the stable ABI, looked up at run time, so the binary
 * works in a Python host of another minor version too.
 */
#include <Python.h>
#undef Py_CompileString   /* a macro of the full API; the stable-ABI function is what we call */

#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "fmi2Functions.h"

#ifndef QUADFMU_LIBPYTHON
#error "QUADFMU_LIBPYTHON must be defined"
#endif

#define CORE_NAME "libpythonfmu-export.so"
#define BOOT_NAME "quadfmu_boot.py"

/* ---- pythonfmu's functions ------------------------------------------------ */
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

/* ---- the Python C API, looked up at run time (stable ABI except PyConfig) --- */
#define PY_FUNCS(X) \
    X(int, Py_IsInitialized, (void)) \
    X(const char *, Py_GetVersion, (void)) \
    X(void, PyConfig_InitPythonConfig, (PyConfig *)) \
    X(PyStatus, PyConfig_SetBytesString, (PyConfig *, wchar_t **, const char *)) \
    X(PyStatus, Py_InitializeFromConfig, (const PyConfig *)) \
    X(void, PyConfig_Clear, (PyConfig *)) \
    X(int, PyStatus_Exception, (PyStatus)) \
    X(PyThreadState *, PyEval_SaveThread, (void)) \
    X(PyGILState_STATE, PyGILState_Ensure, (void)) \
    X(void, PyGILState_Release, (PyGILState_STATE)) \
    X(PyObject *, Py_CompileString, (const char *, const char *, int)) \
    X(PyObject *, PyEval_EvalCode, (PyObject *, PyObject *, PyObject *)) \
    X(PyObject *, PyEval_GetBuiltins, (void)) \
    X(PyObject *, PyDict_New, (void)) \
    X(int, PyDict_SetItemString, (PyObject *, const char *, PyObject *)) \
    X(PyObject *, PyDict_GetItemString, (PyObject *, const char *)) \
    X(PyObject *, PyObject_GetAttrString, (PyObject *, const char *)) \
    X(PyObject *, PyUnicode_DecodeFSDefault, (const char *)) \
    X(const char *, PyUnicode_AsUTF8AndSize, (PyObject *, Py_ssize_t *)) \
    X(PyObject *, PyObject_CallFunctionObjArgs, (PyObject *, ...)) \
    X(PyObject *, PyObject_Str, (PyObject *)) \
    X(int, PyObject_IsTrue, (PyObject *)) \
    X(PyObject *, PyModule_GetDict, (PyObject *)) \
    X(PyObject *, PyBool_FromLong, (long)) \
    X(void, PyErr_Fetch, (PyObject **, PyObject **, PyObject **)) \
    X(void, Py_IncRef, (PyObject *)) \
    X(void, Py_DecRef, (PyObject *)) \
    X(void, PyErr_Clear, (void)) \
    X(PyObject *, PyErr_Occurred, (void)) \
    X(PyObject *, PyDict_GetItem, (PyObject *, PyObject *)) \
    X(int, PyDict_SetItem, (PyObject *, PyObject *, PyObject *)) \
    X(PyObject *, PyFloat_FromDouble, (double)) \
    X(double, PyFloat_AsDouble, (PyObject *)) \
    X(PyObject *, PyLong_FromLong, (long)) \
    X(PyObject *, PyTuple_New, (Py_ssize_t)) \
    X(int, PyTuple_SetItem, (PyObject *, Py_ssize_t, PyObject *)) \
    X(PyObject *, PyTuple_GetItem, (PyObject *, Py_ssize_t)) \
    X(Py_ssize_t, PyTuple_Size, (PyObject *)) \
    X(Py_ssize_t, PyList_Size, (PyObject *)) \
    X(PyObject *, PyList_GetItem, (PyObject *, Py_ssize_t)) \
    X(int, PyList_SetSlice, (PyObject *, Py_ssize_t, Py_ssize_t, PyObject *)) \
    X(long, PyLong_AsLong, (PyObject *)) \
    X(PyObject *, PyObject_Repr, (PyObject *))

static struct {
#define X(ret, name, args) ret (*name) args;
    PY_FUNCS(X)
#undef X
} py;

static pthread_once_t boot_once = PTHREAD_ONCE_INIT;
static char boot_error[4096];
static char here[4096];          /* this binary's folder, with a trailing '/' */
static void *core_handle;
static pthread_once_t exit_once = PTHREAD_ONCE_INIT;
static pthread_mutex_t boot_lock = PTHREAD_MUTEX_INITIALIZER;

static void release_python(void)
{
    void (*finalize)(void) = (void (*)(void))dlsym(core_handle, "finalizePythonInterpreter");
    if (finalize) finalize();
}

static void register_exit(void) { atexit(release_python); }

static int resolve_python(void)
{
#define X(ret, name, args) \
    py.name = (ret (*) args)dlsym(RTLD_DEFAULT, #name); \
    if (py.name == NULL) { \
        snprintf(boot_error, sizeof boot_error, "quadfmu: the Python library in this process has no %s", #name); \
        return -1; \
    }
    PY_FUNCS(X)
#undef X
    return 0;
}

static int start_python(void)
{
    /* PyConfig's layout is this header's: only for the same minor version */
    const char *v = py.Py_GetVersion();
    char want[16];
    snprintf(want, sizeof want, "%d.%d.", PY_MAJOR_VERSION, PY_MINOR_VERSION);
    if (strncmp(v, want, strlen(want)) != 0) {
        snprintf(boot_error, sizeof boot_error,
                 "quadfmu: the process has libpython %.20s loaded but not started; this FMU was built "
                 "for Python %d.%d and cannot start another version", v, PY_MAJOR_VERSION, PY_MINOR_VERSION);
        return -1;
    }
    PyConfig config;
    PyStatus st;
    py.PyConfig_InitPythonConfig(&config);
    config.install_signal_handlers = 0;
    config.parse_argv = 0;
    const char *home = getenv("PYTHONHOME"), *path = getenv("PYTHONPATH");
    if (home == NULL || !home[0]) {
        home = QUADFMU_PYTHONHOME;
        st = py.PyConfig_SetBytesString(&config, &config.home, home);
        if (py.PyStatus_Exception(st)) goto failed;
    }
    if (path == NULL || !path[0]) {
        path = QUADFMU_PYTHONPATH;
        st = py.PyConfig_SetBytesString(&config, &config.pythonpath_env, path);
        if (py.PyStatus_Exception(st)) goto failed;
    }
    st = py.Py_InitializeFromConfig(&config);
    if (py.PyStatus_Exception(st)) goto failed;
    py.PyConfig_Clear(&config);
    py.PyEval_SaveThread();   /* release the GIL: every call takes it with PyGILState_Ensure */
    return 0;
failed:
    py.PyConfig_Clear(&config);
    char stdlib[4200], missing[4400] = "";
    struct stat sb;
    snprintf(stdlib, sizeof stdlib, "%s/lib/python%d.%d/encodings/__init__.py", home, PY_MAJOR_VERSION,
             PY_MINOR_VERSION);
    if (stat(stdlib, &sb) != 0) snprintf(missing, sizeof missing, " (%s does not exist)", stdlib);
    snprintf(boot_error, sizeof boot_error,
             "quadfmu: the Python interpreter (libpython %s, Python home %s%s, PYTHONPATH %s) did not start: "
             "%s%s%s. The FMU needs a Python %d.%d installation with its standard library at that home "
             "(or PYTHONHOME pointing to one) and numpy on the path",
             v, home, missing, path, st.func ? st.func : "", st.func ? ": " : "",
             st.err_msg ? st.err_msg : "unknown error", PY_MAJOR_VERSION, PY_MINOR_VERSION);
    return -1;
}

static void boot(void)
{
    Dl_info self;
    void *h;

    if (!dladdr((void *)&boot, &self) || self.dli_fname == NULL) {
        snprintf(boot_error, sizeof boot_error, "quadfmu: cannot locate the FMU binary");
        return;
    }
    snprintf(here, sizeof here, "%s", self.dli_fname);
    char *slash = strrchr(here, '/');
    if (slash) slash[1] = '\0'; else here[0] = '\0';

    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) {
        /* libpython not loaded globally (not a Python process): load the build's */
        h = dlopen(QUADFMU_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL);
        if (h == NULL) {
            char first[1024];
            snprintf(first, sizeof first, "%s", dlerror());
            h = dlopen(QUADFMU_LIBPYTHON_SONAME, RTLD_NOW | RTLD_GLOBAL);
            if (h == NULL) {
                snprintf(boot_error, sizeof boot_error,
                         "quadfmu: cannot load libpython: %s; and %s on the library path: %s. The FMU needs "
                         "the shared library of Python %d.%d (install it, or add its folder to LD_LIBRARY_PATH)",
                         first, QUADFMU_LIBPYTHON_SONAME, dlerror(), PY_MAJOR_VERSION, PY_MINOR_VERSION);
                return;
            }
        }
    }
    if (resolve_python() != 0) return;
    if (!py.Py_IsInitialized() && start_python() != 0) return;

    char path[4200];
    snprintf(path, sizeof path, "%s%s", here, CORE_NAME);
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

/* ---- instances ----------------------------------------------------------- */
#define NPLANS 8                  /* distinct value-reference arrays kept per direction and instance */

typedef struct {                  /* one array of value references of fmi2SetReal or fmi2GetReal */
    size_t n;
    fmi2ValueReference *vr;       /* a copy of the host's array */
    PyObject **names;             /* the attribute of each (new references); NULL: pythonfmu's path */
} plan_t;

typedef struct {
    fmi2CallbackFunctions host;   /* the host's callbacks, copied */
    fmi2CallbackFunctions mine;   /* what pythonfmu gets: our logger, environment = this record */
    fmi2Component component;      /* pythonfmu's */
    char *name;
    char *resources;              /* decoded path of the resources folder */
    int errors;                   /* messages logged with fmi2Error or fmi2Fatal */
    int logging;                  /* the host's fmi2SetDebugLogging / loggingOn */
    size_t ncategories;
    char **categories;
    int have_time;
    double next_time;             /* the communication point the next fmi2DoStep must have */
    int reference;                /* QUADFMU_PYBOOT_REFERENCE: everything through pythonfmu */
    int fatal;                    /* a fatal message was logged: pythonfmu may have released its instance */
    PyObject *recorder;           /* quadfmu_boot's recorder of the instance pythonfmu created */
    PyObject *self, *dict, *plan; /* that instance, its __dict__, its _quadfmu_plan; NULL: no fast path */
    PyObject *do_step, *queue;    /* its bound do_step and its log queue (list); NULL: pythonfmu's DoStep */
    int stepped;                  /* a DoStep went the fast way: the two below answer the status calls */
    int wants_terminate;          /* pythonfmu's Fmi2Component: do_step returned False */
    double last_successful_time;  /* pythonfmu's Fmi2Component.lastSuccessfulTime */
    plan_t plans[2][NPLANS];      /* [0] fmi2GetReal, [1] fmi2SetReal */
    int nplans[2];
    unsigned magic;               /* PB_MAGIC while the instance lives, cleared at fmi2FreeInstance */
} instance_t;

/* a host that frees twice or calls after fmi2FreeInstance gets fmi2Error (no message: the
 * logger went with the instance), never a crash, as long as the freed block was not reused */
#define PB_MAGIC 0x5150594du   /* "QPYM" */
#define ALIVE(r) ((r) != NULL && (r)->magic == PB_MAGIC)

typedef struct {                  /* what fmi2GetFMUstate hands the host */
    fmi2FMUstate inner;
    int errors, have_time;
    double next_time;
} state_t;

static void emit(const fmi2CallbackFunctions *f, fmi2String name, fmi2Status status, fmi2String category,
                 const char *message)
{
    if (f == NULL || f->logger == NULL) return;
    /* the logger is printf-like: a message with '%' goes as the argument of "%s" */
    if (strchr(message, '%'))
        f->logger(f->componentEnvironment, name, status, category, "%s", message);
    else
        f->logger(f->componentEnvironment, name, status, category, message);
}

static int wanted(const instance_t *r, fmi2Status status, fmi2String category)
{
    if (status == fmi2Error || status == fmi2Fatal) return 1;
    if (!r->logging) return 0;
    if (r->ncategories == 0) return 1;
    for (size_t i = 0; i < r->ncategories; i++)
        if (category && strcmp(category, r->categories[i]) == 0) return 1;
    return 0;
}

static void report(instance_t *r, fmi2Status status, const char *fmt, ...)
{
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (status == fmi2Error || status == fmi2Fatal) r->errors++;
    const char *category = status == fmi2Error ? "logStatusError" : status == fmi2Fatal ? "logStatusFatal" : "logAll";
    if (wanted(r, status, category)) emit(&r->host, r->name, status, category, msg);
}

static void interposed_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                              fmi2String category, fmi2String message, ...)
{
    /* pythonfmu passes each message as the format string itself, with no arguments */
    instance_t *r = (instance_t *)env;
    if (status == fmi2Error || status == fmi2Fatal) r->errors++;
    if (status == fmi2Fatal) r->fatal = 1;
    if (message && wanted(r, status, category)) emit(&r->host, name, status, category, message);
}

static void clear_categories(instance_t *r)
{
    for (size_t i = 0; i < r->ncategories; i++) free(r->categories[i]);
    free(r->categories);
    r->categories = NULL;
    r->ncategories = 0;
}

/* drop the fast path's objects and plans (GIL held) */
static void fast_detach(instance_t *r)
{
    for (int d = 0; d < 2; d++) {
        for (int i = 0; i < r->nplans[d]; i++) {
            plan_t *p = &r->plans[d][i];
            if (p->names)
                for (size_t j = 0; j < p->n; j++) py.Py_DecRef(p->names[j]);
            free(p->names);
            free(p->vr);
        }
        r->nplans[d] = 0;
    }
    PyObject **objs[] = {&r->queue, &r->do_step, &r->plan, &r->dict, &r->self};
    for (size_t i = 0; i < sizeof objs / sizeof *objs; i++) {
        if (*objs[i]) py.Py_DecRef(*objs[i]);
        *objs[i] = NULL;
    }
}

/* the instance pythonfmu created last (at fmi2Instantiate or fmi2Reset), for the fast paths
 * (GIL held); without a recorder, in the reference mode or for a class without _quadfmu_plan:
 * none */
static void fast_attach(instance_t *r)
{
    fast_detach(r);
    if (r->recorder == NULL || r->reference || r->fatal) return;
    r->self = py.PyObject_GetAttrString(r->recorder, "last");
    if (r->self) r->dict = py.PyObject_GetAttrString(r->self, "__dict__");
    if (r->dict) r->plan = py.PyObject_GetAttrString(r->self, "_quadfmu_plan");
    if (r->plan) r->do_step = py.PyObject_GetAttrString(r->self, "do_step");
    PyObject *get_queue = r->do_step ? py.PyObject_GetAttrString(r->self, "_get_log_queue") : NULL;
    if (get_queue) {
        r->queue = py.PyObject_CallFunctionObjArgs(get_queue, NULL);   /* pythonfmu's pMessages_ */
        py.Py_DecRef(get_queue);
    }
    if (r->queue == NULL || py.PyList_Size(r->queue) < 0) fast_detach(r);
    py.PyErr_Clear();
}

/* the messages the instance queued, to the logger as pythonfmu's clearLogBuffer sends them
 * (GIL held) */
static void flush_queue(instance_t *r)
{
    Py_ssize_t n = py.PyList_Size(r->queue);
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *m = py.PyList_GetItem(r->queue, i);   /* borrowed */
        PyObject *text = m ? py.PyObject_GetAttrString(m, "msg") : NULL;
        PyObject *cat = m ? py.PyObject_GetAttrString(m, "category") : NULL;
        PyObject *status = m ? py.PyObject_GetAttrString(m, "status") : NULL;
        long st = status ? py.PyLong_AsLong(status) : (long)fmi2Error;
        const char *t = text ? py.PyUnicode_AsUTF8AndSize(text, NULL) : NULL;
        const char *c = cat ? py.PyUnicode_AsUTF8AndSize(cat, NULL) : NULL;   /* None: no category */
        py.PyErr_Clear();
        interposed_logger(r, r->name, (fmi2Status)st, c && c[0] ? c : NULL, t ? t : "(message not text)");
        if (text) py.Py_DecRef(text);
        if (cat) py.Py_DecRef(cat);
        if (status) py.Py_DecRef(status);
    }
    if (n > 0) py.PyList_SetSlice(r->queue, 0, n, NULL);
    py.PyErr_Clear();
}

/* pythonfmu's fmi2DoStep on the kept instance (GIL taken here): fmi2OK, fmi2Discard (do_step
 * returned False) or fmi2Fatal (an exception escaped it, logged as pythonfmu logs it) */
static fmi2Status fast_do_step(instance_t *r, double t, double h)
{
    PyGILState_STATE gs = py.PyGILState_Ensure();
    PyObject *a = py.PyFloat_FromDouble(t), *b = py.PyFloat_FromDouble(h);
    PyObject *res = a && b ? py.PyObject_CallFunctionObjArgs(r->do_step, a, b, NULL) : NULL;
    if (a) py.Py_DecRef(a);
    if (b) py.Py_DecRef(b);
    fmi2Status st;
    if (res == NULL) {
        PyObject *et = NULL, *ev = NULL, *tb = NULL;
        py.PyErr_Fetch(&et, &ev, &tb);
        flush_queue(r);
        PyObject *repr = ev ? py.PyObject_Repr(ev) : NULL;
        const char *text = repr ? py.PyUnicode_AsUTF8AndSize(repr, NULL) : NULL;
        char msg[2048];
        snprintf(msg, sizeof msg, "Fatal py exception encountered: [doStep] PyObject_CallMethod\n%s",
                 text ? text : "unknown error");
        py.PyErr_Clear();
        if (repr) py.Py_DecRef(repr);
        if (et) py.Py_DecRef(et);
        if (ev) py.Py_DecRef(ev);
        if (tb) py.Py_DecRef(tb);
        r->fatal = 1;
        interposed_logger(r, r->name, fmi2Fatal, NULL, msg);
        st = fmi2Fatal;
    } else {
        int ok = py.PyObject_IsTrue(res) != 0;   /* pythonfmu: static_cast<bool>, -1 is true */
        py.Py_DecRef(res);
        py.PyErr_Clear();
        flush_queue(r);
        r->stepped = 1;
        r->last_successful_time = ok ? t + h : t;
        if (!ok) r->wants_terminate = 1;
        st = ok ? fmi2OK : fmi2Discard;
    }
    py.PyGILState_Release(gs);
    return st;
}

/* the plan of this array of value references (GIL held); NULL when NPLANS are kept already */
static plan_t *plan_for(instance_t *r, int setting, const fmi2ValueReference vr[], size_t nvr)
{
    plan_t *ps = r->plans[setting];
    for (int i = 0; i < r->nplans[setting]; i++)
        if (ps[i].n == nvr && memcmp(ps[i].vr, vr, nvr * sizeof *vr) == 0) return &ps[i];
    if (r->nplans[setting] == NPLANS) return NULL;
    plan_t *p = &ps[r->nplans[setting]];
    p->vr = (fmi2ValueReference *)malloc(nvr * sizeof *vr);
    if (p->vr == NULL) return NULL;
    memcpy(p->vr, vr, nvr * sizeof *vr);
    p->n = nvr;
    p->names = NULL;
    r->nplans[setting]++;
    /* self._quadfmu_plan(setting, vrs): the vrs as pythonfmu passes them (Py_BuildValue "i") */
    PyObject *key = py.PyTuple_New((Py_ssize_t)nvr), *flag = py.PyBool_FromLong(setting), *res = NULL;
    int ok = key != NULL && flag != NULL;
    for (size_t i = 0; ok && i < nvr; i++) {
        PyObject *v = py.PyLong_FromLong((long)(int)vr[i]);
        ok = v != NULL && py.PyTuple_SetItem(key, (Py_ssize_t)i, v) == 0;
    }
    if (ok) res = py.PyObject_CallFunctionObjArgs(r->plan, flag, key, NULL);
    if (res && py.PyTuple_Size(res) == (Py_ssize_t)nvr
        && (p->names = (PyObject **)calloc(nvr, sizeof *p->names)) != NULL) {
        for (size_t i = 0; i < nvr; i++) {
            p->names[i] = py.PyTuple_GetItem(res, (Py_ssize_t)i);
            py.Py_IncRef(p->names[i]);
        }
    }
    py.PyErr_Clear();   /* None (not a tuple) or an error: pythonfmu's path for this array */
    if (res) py.Py_DecRef(res);
    if (flag) py.Py_DecRef(flag);
    if (key) py.Py_DecRef(key);
    return p;
}

static int fast_ok(const instance_t *r, size_t nvr)
{
    return r->self != NULL && r->errors == 0 && !r->fatal && nvr > 0;
}

static void free_record(instance_t *r)
{
    clear_categories(r);
    free(r->name);
    free(r->resources);
    free(r);
}

/* an error logged during the call makes it fmi2Error (pythonfmu says OK or Discard) */
static fmi2Status checked(instance_t *r, int errors_before, fmi2Status st)
{
    if (r->errors > errors_before && st != fmi2Fatal) return fmi2Error;
    return st;
}

/* file:///p, file:/p, file://localhost/p or a plain path; %XX decoded; no trailing '/' */
static char *resource_path(const char *uri)
{
    const char *p = uri;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file://", 7) == 0) p += 7;
    else if (strncmp(p, "file:", 5) == 0) p += 5;
    char *out = malloc(strlen(p) + 1), *o = out;
    if (out == NULL) return NULL;
    for (; *p; p++) {
        unsigned int byte;
        if (p[0] == '%' && p[1] && p[2] && sscanf(p + 1, "%2x", &byte) == 1) { *o++ = (char)byte; p += 2; }
        else *o++ = *p;
    }
    *o = '\0';
    while (o - out > 1 && o[-1] == '/') *--o = '\0';
    return out;
}

/* resources/quadfmu_guid.txt (written by the build: the guid of modelDescription.xml, which
 * hosts such as fmpy do not extract); 0 on success */
static int model_guid(const char *resources, char *guid, size_t size, char *why, size_t why_size)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/quadfmu_guid.txt", resources);
    FILE *f = fopen(path, "rb");
    if (f == NULL) { snprintf(why, why_size, "cannot read %s", path); return -1; }
    size_t n = fread(guid, 1, size - 1, f);
    fclose(f);
    guid[n] = '\0';
    while (n > 0 && (guid[n - 1] == '\n' || guid[n - 1] == '\r' || guid[n - 1] == ' ')) guid[--n] = '\0';
    if (n == 0) { snprintf(why, why_size, "%s is empty", path); return -1; }
    return 0;
}

/* the pending Python exception as text (GIL held) */
static void python_error(char *out, size_t size, const char *what)
{
    PyObject *t = NULL, *v = NULL, *tb = NULL;
    py.PyErr_Fetch(&t, &v, &tb);
    const char *text = NULL;
    PyObject *s = v ? py.PyObject_Str(v) : NULL;
    if (s) text = py.PyUnicode_AsUTF8AndSize(s, NULL);
    snprintf(out, size, "quadfmu: %s: %s", what, text ? text : "unknown Python error");
    if (s) py.Py_DecRef(s);
    if (t) py.Py_DecRef(t);
    if (v) py.Py_DecRef(v);
    if (tb) py.Py_DecRef(tb);
}

/* quadfmu_boot.py as a module: executed once per process and content (cached in sys.modules
 * under a name with the sha256 of the file, so a copy of this binary that the host unloads and
 * loads again leaves nothing behind); a new reference or NULL with err set (GIL held) */
static const char BOOT_LOADER[] =
    "import hashlib, sys, types\n"
    "src = open(path, 'rb').read()\n"
    "key = '_quadfmu_boot_' + hashlib.sha256(src).hexdigest()[:16]\n"
    "boot = sys.modules.get(key)\n"
    "if boot is None:\n"
    "    boot = types.ModuleType(key)\n"
    "    boot.__file__ = path\n"
    "    exec(compile(src, path, 'exec'), boot.__dict__)\n"
    "    sys.modules[key] = boot\n";

static PyObject *boot_module(const char *resources, char *err, size_t size)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/%s", resources, BOOT_NAME);
    PyObject *ns = py.PyDict_New();
    PyObject *file = py.PyUnicode_DecodeFSDefault(path);
    PyObject *code = py.Py_CompileString(BOOT_LOADER, "<quadfmu_pyboot>", Py_file_input);
    PyObject *res = NULL, *boot = NULL;
    if (ns && file && code && py.PyDict_SetItemString(ns, "__builtins__", py.PyEval_GetBuiltins()) == 0
        && py.PyDict_SetItemString(ns, "path", file) == 0)
        res = py.PyEval_EvalCode(code, ns, ns);
    if (res == NULL) {
        python_error(err, size, path);
    } else {
        boot = py.PyDict_GetItemString(ns, "boot");
        if (boot) py.Py_IncRef(boot);
        py.Py_DecRef(res);
    }
    if (ns) py.Py_DecRef(ns);
    if (file) py.Py_DecRef(file);
    if (code) py.Py_DecRef(code);
    return boot;
}

/* boot.<fn>(a, b) (GIL held); a new reference or NULL with err set */
static PyObject *boot_call(const char *resources, const char *fn, char *err, size_t size, PyObject *a, PyObject *b)
{
    PyObject *boot = boot_module(resources, err, size);
    if (boot == NULL) return NULL;
    PyObject *f = py.PyObject_GetAttrString(boot, fn);
    PyObject *res = f ? py.PyObject_CallFunctionObjArgs(f, a, b, NULL) : NULL;
    if (res == NULL) python_error(err, size, fn);
    if (f) py.Py_DecRef(f);
    py.Py_DecRef(boot);
    return res;
}

/* boot.error (GIL held) */
static void boot_error_text(const char *resources, char *out, size_t size)
{
    PyObject *boot = boot_module(resources, out, size);
    PyObject *e = boot ? py.PyObject_GetAttrString(boot, "error") : NULL;
    const char *text = e ? py.PyUnicode_AsUTF8AndSize(e, NULL) : NULL;
    snprintf(out, size, "quadfmu: %s", text && text[0] ? text : "the FMU's Python code did not load");
    if (e) py.Py_DecRef(e);
    if (boot) py.Py_DecRef(boot);
}

/* ---- exported FMI functions ------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    if (instanceName == NULL) instanceName = "";
    if (functions == NULL) return NULL;
    instance_t *r = (instance_t *)calloc(1, sizeof *r);
    if (r == NULL) return NULL;
    r->host = *functions;
    r->mine = *functions;
    r->mine.logger = interposed_logger;
    r->mine.componentEnvironment = r;
    r->name = strdup(instanceName);
    r->logging = loggingOn != fmi2False;
    const char *ref = getenv("QUADFMU_PYBOOT_REFERENCE");
    r->reference = ref != NULL && ref[0] && strcmp(ref, "0") != 0;
    char msg[4096];

    pthread_once(&boot_once, boot);
    if (boot_error[0]) {
        report(r, fmi2Fatal, "%s", boot_error);
        goto fail;
    }
    if (fmuType != fmi2CoSimulation) {
        report(r, fmi2Error, "fmi2Instantiate: this FMU is co-simulation only; fmuType %d (%s) requested",
               (int)fmuType, fmuType == fmi2ModelExchange ? "fmi2ModelExchange" : "unknown");
        goto fail;
    }
    if (fmuResourceLocation == NULL || (r->resources = resource_path(fmuResourceLocation)) == NULL
        || r->resources[0] != '/') {
        report(r, fmi2Error, "fmi2Instantiate: fmuResourceLocation %s is not a file: URI or absolute path "
               "of the FMU's resources folder", fmuResourceLocation ? fmuResourceLocation : "(null)");
        goto fail;
    }
    char guid[256];
    if (model_guid(r->resources, guid, sizeof guid, msg, sizeof msg) != 0) {
        report(r, fmi2Error, "fmi2Instantiate: cannot check the GUID: %s", msg);
        goto fail;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, guid) != 0) {
        report(r, fmi2Error, "fmi2Instantiate: GUID %s does not match this FMU's %s (its modelDescription.xml): "
               "the host read the model description of another build", fmuGUID ? fmuGUID : "(null)", guid);
        goto fail;
    }

    /* the FMU's Python code in its own namespace; pythonfmu's findClass gets the class */
    pthread_mutex_lock(&boot_lock);
    PyGILState_STATE gs = py.PyGILState_Ensure();
    PyObject *entry = NULL, *res_path = NULL;
    msg[0] = '\0';
    res_path = py.PyUnicode_DecodeFSDefault(r->resources);
    entry = res_path ? boot_call(r->resources, "enter", msg, sizeof msg, res_path, NULL) : NULL;
    if (entry != NULL && !py.PyObject_IsTrue(entry)) {
        boot_error_text(r->resources, msg, sizeof msg);
        py.Py_DecRef(entry);
        entry = NULL;
    }
    if (entry != NULL) py.Py_IncRef(py.PyModule_GetDict(entry));   /* the reference findClass releases */
    py.PyGILState_Release(gs);
    pthread_mutex_unlock(&boot_lock);
    if (res_path == NULL || entry == NULL) {
        if (res_path) { gs = py.PyGILState_Ensure(); py.Py_DecRef(res_path); py.PyGILState_Release(gs); }
        report(r, fmi2Fatal, "fmi2Instantiate: %s", msg[0] ? msg : "quadfmu: Python error");
        goto fail;
    }

    r->component = core.Instantiate(instanceName, fmuType, fmuGUID, r->resources, &r->mine, visible, fmi2True);

    gs = py.PyGILState_Ensure();
    PyObject *ok = py.PyBool_FromLong(r->component != NULL);
    PyObject *left = boot_call(r->resources, "leave", msg, sizeof msg, entry, ok);
    if (left) py.Py_DecRef(left);
    if (r->component != NULL) {
        r->recorder = py.PyObject_GetAttrString(entry, "");   /* see quadfmu_boot.enter */
        fast_attach(r);
    }
    py.PyErr_Clear();
    py.Py_DecRef(ok);
    py.Py_DecRef(entry);
    py.Py_DecRef(res_path);
    py.PyGILState_Release(gs);
    if (r->component == NULL) goto fail;   /* pythonfmu logged why (forwarded: fatal) */
    if (left == NULL) report(r, fmi2Warning, "fmi2Instantiate: %s", msg);
    pthread_once(&exit_once, register_exit);  /* after pythonfmu created its static */
    r->magic = PB_MAGIC;
    return r;
fail:
    free_record(r);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c)
{
    instance_t *r = (instance_t *)c;
    if (!ALIVE(r)) return;
    *(volatile unsigned *)&r->magic = 0;   /* volatile: a store before free() is otherwise dropped */
    core.FreeInstance(r->component);
    PyGILState_STATE gs = py.PyGILState_Ensure();
    char msg[1024];
    PyObject *res_path = py.PyUnicode_DecodeFSDefault(r->resources);
    PyObject *res = res_path ? boot_call(r->resources, "release", msg, sizeof msg, res_path, NULL) : NULL;
    if (res) py.Py_DecRef(res);
    fast_detach(r);
    if (r->recorder) py.Py_DecRef(r->recorder);
    r->recorder = NULL;
    if (res_path) py.Py_DecRef(res_path);
    py.PyGILState_Release(gs);
    free_record(r);
}

#define UNWRAP instance_t *r = (instance_t *)c; if (!ALIVE(r)) return fmi2Error; int before = r->errors;
#define FORWARD(name, ...) UNWRAP return checked(r, before, core.name(r->component, __VA_ARGS__));
#define FORWARD0(name) UNWRAP return checked(r, before, core.name(r->component));

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    /* pythonfmu keeps logging everything to the wrapper, which filters */
    instance_t *r = (instance_t *)c;
    if (!ALIVE(r)) return fmi2Error;
    clear_categories(r);
    r->logging = loggingOn != fmi2False;
    if (r->logging && nCategories > 0 && categories != NULL) {
        r->categories = calloc(nCategories, sizeof *r->categories);
        if (r->categories == NULL) return fmi2Error;
        for (size_t i = 0; i < nCategories; i++)
            if (categories[i]) r->categories[r->ncategories++] = strdup(categories[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    UNWRAP
    fmi2Status st = checked(r, before, core.SetupExperiment(r->component, toleranceDefined, tolerance, startTime,
                                                            stopTimeDefined, stopTime));
    if (st <= fmi2Warning) { r->have_time = 1; r->next_time = startTime; }
    return st;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { FORWARD0(EnterInitializationMode) }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { FORWARD0(ExitInitializationMode) }
fmi2Status fmi2Terminate(fmi2Component c) { FORWARD0(Terminate) }

fmi2Status fmi2Reset(fmi2Component c)
{
    UNWRAP
    fmi2Status st = checked(r, before, core.Reset(r->component));
    if (st <= fmi2Warning) { r->errors = 0; r->have_time = 0; }
    PyGILState_STATE gs = py.PyGILState_Ensure();
    fast_attach(r);   /* pythonfmu made a new instance */
    py.PyGILState_Release(gs);
    return st;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    UNWRAP
    if (fast_ok(r, nvr) && vr != NULL && value != NULL) {
        PyGILState_STATE gs = py.PyGILState_Ensure();
        plan_t *p = plan_for(r, 0, vr, nvr);
        size_t i = 0;
        if (p && p->names) {
            for (; i < nvr; i++) {
                PyObject *o = py.PyDict_GetItem(r->dict, p->names[i]);   /* borrowed */
                if (o == NULL) break;
                double x = py.PyFloat_AsDouble(o);
                if (x == -1.0 && py.PyErr_Occurred()) { py.PyErr_Clear(); break; }
                value[i] = x;
            }
        }
        py.PyGILState_Release(gs);
        if (p && p->names && i == nvr) return fmi2OK;
    }
    return checked(r, before, core.GetReal(r->component, vr, nvr, value));
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{ FORWARD(GetInteger, vr, nvr, value) }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{ FORWARD(GetBoolean, vr, nvr, value) }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{ FORWARD(GetString, vr, nvr, value) }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    UNWRAP
    if (fast_ok(r, nvr) && vr != NULL && value != NULL) {
        PyGILState_STATE gs = py.PyGILState_Ensure();
        plan_t *p = plan_for(r, 1, vr, nvr);
        size_t i = 0;
        if (p && p->names) {
            for (; i < nvr; i++) {
                PyObject *x = py.PyFloat_FromDouble(value[i]);
                int bad = x == NULL || py.PyDict_SetItem(r->dict, p->names[i], x) != 0;
                if (x) py.Py_DecRef(x);
                if (bad) { py.PyErr_Clear(); break; }
            }
        }
        py.PyGILState_Release(gs);
        if (p && p->names && i == nvr) return fmi2OK;
    }
    return checked(r, before, core.SetReal(r->component, vr, nvr, value));
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{ FORWARD(SetInteger, vr, nvr, value) }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{ FORWARD(SetBoolean, vr, nvr, value) }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{ FORWARD(SetString, vr, nvr, value) }

/* a state is pythonfmu's plus the wrapper's bookkeeping (expected time, errors) */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    UNWRAP
    if (FMUstate == NULL) return fmi2Error;
    state_t *s = (state_t *)*FMUstate;
    if (s == NULL) {
        s = (state_t *)calloc(1, sizeof *s);
        if (s == NULL) return fmi2Error;
    } else if (s->inner != NULL) {
        core.FreeFMUstate(r->component, &s->inner);
        s->inner = NULL;
    }
    fmi2Status st = checked(r, before, core.GetFMUstate(r->component, &s->inner));
    s->errors = r->errors;
    s->have_time = r->have_time;
    s->next_time = r->next_time;
    *FMUstate = s;
    return st;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    UNWRAP
    state_t *s = (state_t *)FMUstate;
    if (s == NULL) return fmi2Error;
    fmi2Status st = checked(r, before, core.SetFMUstate(r->component, s->inner));
    if (st <= fmi2Warning) {
        r->errors = s->errors;
        r->have_time = s->have_time;
        r->next_time = s->next_time;
    }
    return st;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    UNWRAP
    if (FMUstate == NULL || *FMUstate == NULL) return fmi2OK;
    state_t *s = (state_t *)*FMUstate;
    fmi2Status st = s->inner ? checked(r, before, core.FreeFMUstate(r->component, &s->inner)) : fmi2OK;
    free(s);
    *FMUstate = NULL;
    return st;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    UNWRAP
    if (FMUstate == NULL) return fmi2Error;
    return checked(r, before, core.SerializedFMUstateSize(r->component, ((state_t *)FMUstate)->inner, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    UNWRAP
    if (FMUstate == NULL) return fmi2Error;
    return checked(r, before, core.SerializeFMUstate(r->component, ((state_t *)FMUstate)->inner,
                                                     serializedState, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    UNWRAP
    if (FMUstate == NULL) return fmi2Error;
    state_t *s = (state_t *)calloc(1, sizeof *s);
    if (s == NULL) return fmi2Error;
    fmi2Status st = checked(r, before, core.DeSerializeFMUstate(r->component, serializedState, size, &s->inner));
    if (st > fmi2Warning) { free(s); return st; }
    *FMUstate = s;
    return st;
}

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

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    UNWRAP
    if (r->errors > 0) {
        /* the message of the adapter base and of the native flavour */
        report(r, fmi2Error, "%s: instance failed earlier; terminate it", r->name);
        return fmi2Error;
    }
    if (!isfinite(h) || !(h > 0.0)) {
        report(r, fmi2Error, "fmi2DoStep at t = %.17g: communication step size %.17g must be a finite "
               "number > 0", t, h);
        return fmi2Error;
    }
    if (!isfinite(t)) {
        report(r, fmi2Error, "fmi2DoStep: communication point %.17g is not finite", t);
        return fmi2Error;
    }
    if (r->have_time) {
        double tol = fmin(1e-9 * fmax(1.0, fabs(r->next_time)), 1e-6 * h);
        if (fabs(t - r->next_time) > tol) {
            report(r, fmi2Error, "fmi2DoStep: communication point t = %.17g %s: expected %.17g (the start "
                   "time, then the previous communication point plus its step size)", t,
                   t < r->next_time ? "goes backwards" : "jumps ahead", r->next_time);
            return fmi2Error;
        }
    }
    fmi2Status st = checked(r, before, fast_ok(r, 1) && r->do_step
                                        ? fast_do_step(r, t, h)
                                        : core.DoStep(r->component, t, h, noSetFMUStatePriorToCurrentPoint));
    if (st <= fmi2Warning) { r->have_time = 1; r->next_time = t + h; }
    return st;
}

fmi2Status fmi2CancelStep(fmi2Component c) { FORWARD0(CancelStep) }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{ FORWARD(GetStatus, s, value) }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    UNWRAP
    if (r->stepped && s == fmi2LastSuccessfulTime && value != NULL) {   /* what pythonfmu answers */
        *value = r->last_successful_time;
        return fmi2OK;
    }
    return checked(r, before, core.GetRealStatus(r->component, s, value));
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{ FORWARD(GetIntegerStatus, s, value) }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    UNWRAP
    if (r->stepped && s == fmi2Terminated && value != NULL) {   /* what pythonfmu answers */
        *value = r->wants_terminate ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return checked(r, before, core.GetBooleanStatus(r->component, s, value));
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{ FORWARD(GetStringStatus, s, value) }
