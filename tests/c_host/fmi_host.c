/* fmi_host.c: a minimal FMI 2.0 and 3.0 co-simulation host in plain C (no Python), one source
 * for Linux and Windows.
 *
 *   fmi_host FMU SPEC [FMU SPEC ...]
 *
 * FMU is an .fmu file (extracted with `unzip` into a temporary folder; Linux only) or an
 * already extracted folder.  The host reads fmiVersion, modelIdentifier and guid (FMI 2.0) or
 * instantiationToken (FMI 3.0) from modelDescription.xml, loads the binary of the platform it
 * was compiled for (Linux: dlopen binaries/linux64/<id>.so or binaries/x86_64-linux/<id>.so;
 * Windows: LoadLibrary binaries\win64\<id>.dll or binaries\x86_64-windows\<id>.dll),
 * instantiates, sets parameters in initialization mode, then per step sets the inputs, calls
 * DoStep and reads the outputs; finally terminate and free.  Several pairs run as several
 * instances in one process, in lockstep (all instantiated, then all initialised, then step k
 * of each in turn), as a co-simulation master would; FMI 2.0 and FMI 3.0 FMUs may be mixed; the
 * same FMU given twice is extracted and loaded once (two instances of one binary).
 *
 * SPEC (whitespace separated numbers; every variable Real / Float64):
 *   dt nsteps
 *   np  vr value  ... (np pairs)     parameters, set between enter/exit init
 *   ni  vr ...                       inputs
 *   no  vr ...                       outputs
 *   nsteps rows of ni input values   (row k is set before doStep(k*dt, dt))
 * Output (stdout), each line prefixed by the instance's index i: "i init v..."
 * after exitInitializationMode, then "i step k v..." per step (%.17g, bit-exact),
 * or "i status CALL CODE" at the first call of that instance that returns worse
 * than a warning (that instance then stops, the others go on).  Log messages go to stderr.
 * Exit code 0 when every call was made, 1 on a status stop, 2 on setup errors.
 *
 * Windows (mingw-w64): compile with -D__USE_MINGW_ANSI_STDIO=1, so that printf and scanf are
 * C99's (%.17g round-trips) and not the system C library's.
 */
#define _GNU_SOURCE
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#ifdef _WIN32
#include <windows.h>
#define FMI2_PLATFORM "win64"
#define FMI3_PLATFORM "x86_64-windows"
#define LIB_SUFFIX ".dll"
#define SEP "\\"
#else
#include <dlfcn.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#define FMI2_PLATFORM "linux64"
#define FMI3_PLATFORM "x86_64-linux"
#define LIB_SUFFIX ".so"
#define SEP "/"
extern char **environ;
#endif

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...)
{
    va_list ap;
    (void)env;
    fprintf(stderr, "[%d] %s %s: ", (int)status, name ? name : "", category ? category : "");
    va_start(ap, message);
    vfprintf(stderr, message, ap);
    va_end(ap);
    fputc('\n', stderr);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    fprintf(stderr, "[%d] %s %s: %s\n", (int)status, env ? (const char *)env : "", category ? category : "",
            message ? message : "");
}

static int die(const char *what)
{
    fprintf(stderr, "fmi_host: %s\n", what);
    return 2;
}

static char *read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) { free(buf); buf = NULL; }
    if (buf) buf[n] = '\0';
    fclose(f);
    return buf;
}

/* value of the first attribute NAME="..." in XML (good enough for these attributes) */
static int xml_attr(const char *xml, const char *name, char *out, size_t size)
{
    char key[64];
    snprintf(key, sizeof key, " %s=\"", name);
    const char *p = strstr(xml, key);
    if (!p) return 0;
    p += strlen(key);
    const char *q = strchr(p, '"');
    if (!q || (size_t)(q - p) >= size) return 0;
    memcpy(out, p, (size_t)(q - p));
    out[q - p] = '\0';
    return 1;
}

#ifdef _WIN32
typedef HMODULE Library;
static Library load_library(const char *path) { return LoadLibraryA(path); }
static void *symbol(Library h, const char *name) { return (void *)GetProcAddress(h, name); }
static void load_error(const char *path)
{
    fprintf(stderr, "fmi_host: LoadLibrary %s: error %lu\n", path, (unsigned long)GetLastError());
}
static int absolute_dir(const char *in, char *out, size_t size) { return _fullpath(out, in, size) != NULL; }
static int unzip_to(const char *fmu, char *dir, size_t size)
{
    (void)fmu, (void)dir, (void)size;
    return 0;   /* not on Windows: give an extracted folder */
}
#else
typedef void *Library;
static Library load_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(Library h, const char *name) { return dlsym(h, name); }
static void load_error(const char *path) { fprintf(stderr, "fmi_host: dlopen %s: %s\n", path, dlerror()); }
static int absolute_dir(const char *in, char *out, size_t size) { (void)size; return realpath(in, out) != NULL; }
static int unzip_to(const char *fmu, char *dir, size_t size)
{
    char tmpl[] = "/tmp/fmi_host.XXXXXX";
    pid_t pid;
    int st;
    if (!mkdtemp(tmpl)) return 0;
    snprintf(dir, size, "%s", tmpl);
    char *argv[] = {"unzip", "-q", "-o", (char *)fmu, "-d", dir, NULL};
    if (posix_spawnp(&pid, "unzip", NULL, NULL, argv, environ) != 0) return 0;
    if (waitpid(pid, &st, 0) < 0) return 0;
    return WIFEXITED(st) && WEXITSTATUS(st) == 0;
}
#endif

typedef struct {
    char fmu[4096], dir[4096], id[256], token[256], name[32];
    int fmi;   /* 2 or 3 */
    double dt;
    int nsteps, np, ni, no, stopped;
    unsigned int *pvr, *ivr, *ovr;
    double *pval, *ival, *oval;
    FILE *spec;
    void *c;   /* fmi2Component or fmi3Instance */
    fmi2InstantiateTYPE *Instantiate2;
    fmi2FreeInstanceTYPE *FreeInstance2;
    fmi2SetupExperimentTYPE *SetupExperiment2;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode2;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode2;
    fmi2TerminateTYPE *Terminate2;
    fmi2SetRealTYPE *SetReal2;
    fmi2GetRealTYPE *GetReal2;
    fmi2DoStepTYPE *DoStep2;
    fmi2GetVersionTYPE *GetVersion2;
    fmi3InstantiateCoSimulationTYPE *Instantiate3;
    fmi3FreeInstanceTYPE *FreeInstance3;
    fmi3EnterInitializationModeTYPE *EnterInitializationMode3;
    fmi3ExitInitializationModeTYPE *ExitInitializationMode3;
    fmi3TerminateTYPE *Terminate3;
    fmi3SetFloat64TYPE *SetFloat643;
    fmi3GetFloat64TYPE *GetFloat643;
    fmi3DoStepTYPE *DoStep3;
    fmi3GetVersionTYPE *GetVersion3;
} Model;

/* the FMI calls the host makes, whichever the version: status codes are the same in 2.0 and 3.0 */
static int set_real(Model *m, const unsigned int *vr, int n, const double *v)
{
    return m->fmi == 2 ? (int)m->SetReal2(m->c, vr, (size_t)n, v) : (int)m->SetFloat643(m->c, vr, (size_t)n, v, (size_t)n);
}

static int get_real(Model *m)
{
    return m->fmi == 2 ? (int)m->GetReal2(m->c, m->ovr, (size_t)m->no, m->oval)
                       : (int)m->GetFloat643(m->c, m->ovr, (size_t)m->no, m->oval, (size_t)m->no);
}

static int do_step(Model *m, double t)
{
    fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
    fmi3Float64 last = t;
    return m->fmi == 2 ? (int)m->DoStep2(m->c, t, m->dt, fmi2True)
                       : (int)m->DoStep3(m->c, t, m->dt, fmi3True, &event, &terminate, &early, &last);
}

static int setup(Model *m, const char *fmu, const char *specfile, const Model *prev, int nprev)
{
    char path[8192], version[16];
    struct stat st;
    snprintf(m->fmu, sizeof m->fmu, "%s", fmu);
    m->dir[0] = '\0';
    for (int j = 0; j < nprev; j++)  /* the same FMU again: one extraction, one binary */
        if (strcmp(prev[j].fmu, fmu) == 0) snprintf(m->dir, sizeof m->dir, "%s", prev[j].dir);
    if (m->dir[0]) {
    } else if (stat(fmu, &st) != 0) {
        return die("FMU not found");
    } else if (S_ISDIR(st.st_mode)) {
        if (!absolute_dir(fmu, m->dir, sizeof m->dir)) return die("cannot make the FMU folder's path absolute");
    } else if (!unzip_to(fmu, m->dir, sizeof m->dir)) {
        return die("unzip failed (on Windows, give an extracted folder)");
    }

    snprintf(path, sizeof path, "%s" SEP "modelDescription.xml", m->dir);
    char *xml = read_file(path);
    if (!xml) return die("no modelDescription.xml");
    if (!xml_attr(xml, "fmiVersion", version, sizeof version)) return die("fmiVersion missing");
    m->fmi = version[0] == '3' ? 3 : 2;
    if (!xml_attr(xml, "modelIdentifier", m->id, sizeof m->id)
        || !xml_attr(xml, m->fmi == 2 ? "guid" : "instantiationToken", m->token, sizeof m->token))
        return die("modelIdentifier or guid / instantiationToken missing");
    free(xml);

    FILE *spec = m->spec = fopen(specfile, "r");
    if (!spec) return die("cannot open SPEC");
    if (fscanf(spec, "%lf %d %d", &m->dt, &m->nsteps, &m->np) != 3) return die("bad SPEC header");
    m->pvr = calloc((size_t)m->np + 1, sizeof *m->pvr);
    m->pval = calloc((size_t)m->np + 1, sizeof *m->pval);
    for (int i = 0; i < m->np; i++)
        if (fscanf(spec, "%u %lf", &m->pvr[i], &m->pval[i]) != 2) return die("bad SPEC parameters");
    if (fscanf(spec, "%d", &m->ni) != 1) return die("bad SPEC inputs");
    m->ivr = calloc((size_t)m->ni + 1, sizeof *m->ivr);
    m->ival = calloc((size_t)m->ni + 1, sizeof *m->ival);
    for (int i = 0; i < m->ni; i++)
        if (fscanf(spec, "%u", &m->ivr[i]) != 1) return die("bad SPEC inputs");
    if (fscanf(spec, "%d", &m->no) != 1) return die("bad SPEC outputs");
    m->ovr = calloc((size_t)m->no + 1, sizeof *m->ovr);
    m->oval = calloc((size_t)m->no + 1, sizeof *m->oval);
    for (int i = 0; i < m->no; i++)
        if (fscanf(spec, "%u", &m->ovr[i]) != 1) return die("bad SPEC outputs");

    snprintf(path, sizeof path, "%s" SEP "binaries" SEP "%s" SEP "%s" LIB_SUFFIX, m->dir,
             m->fmi == 2 ? FMI2_PLATFORM : FMI3_PLATFORM, m->id);
    Library h = load_library(path);
    if (!h) { load_error(path); return 2; }
#define LOAD(field, name) m->field = (void *)symbol(h, name); \
    if (!m->field) return die("missing " name);
    if (m->fmi == 2) {
        LOAD(Instantiate2, "fmi2Instantiate") LOAD(FreeInstance2, "fmi2FreeInstance")
        LOAD(SetupExperiment2, "fmi2SetupExperiment") LOAD(EnterInitializationMode2, "fmi2EnterInitializationMode")
        LOAD(ExitInitializationMode2, "fmi2ExitInitializationMode") LOAD(Terminate2, "fmi2Terminate")
        LOAD(SetReal2, "fmi2SetReal") LOAD(GetReal2, "fmi2GetReal") LOAD(DoStep2, "fmi2DoStep")
        LOAD(GetVersion2, "fmi2GetVersion")
        if (strcmp(m->GetVersion2(), "2.0") != 0) return die("not FMI 2.0");
    } else {
        LOAD(Instantiate3, "fmi3InstantiateCoSimulation") LOAD(FreeInstance3, "fmi3FreeInstance")
        LOAD(EnterInitializationMode3, "fmi3EnterInitializationMode")
        LOAD(ExitInitializationMode3, "fmi3ExitInitializationMode") LOAD(Terminate3, "fmi3Terminate")
        LOAD(SetFloat643, "fmi3SetFloat64") LOAD(GetFloat643, "fmi3GetFloat64") LOAD(DoStep3, "fmi3DoStep")
        LOAD(GetVersion3, "fmi3GetVersion")
        if (strncmp(m->GetVersion3(), "3.", 2) != 0) return die("not FMI 3.0");
    }
#undef LOAD
    return 0;
}

static void print_outputs(int i, const Model *m, const char *what)
{
    printf("%d %s", i, what);
    for (int j = 0; j < m->no; j++) printf(" %.17g", m->oval[j]);
    printf("\n");
}

/* a call of instance i (its FMI 2.0 / 3.0 name); on a status worse than a warning the instance stops */
#define CHECK(call, name) \
    if (!m->stopped) { int s_ = (call); \
        if (s_ > fmi2Warning) { printf("%d status fmi%d%s %d\n", i, m->fmi, name, s_); m->stopped = 1; rc = 1; } }

int main(int argc, char **argv)
{
    if (argc < 3 || argc % 2 != 1) return die("usage: fmi_host FMU SPEC [FMU SPEC ...]");
    int n = (argc - 1) / 2, rc = 0, nsteps = 0;
    Model *models = calloc((size_t)n, sizeof *models);
    fmi2CallbackFunctions cb = {logger2, calloc, free, NULL, NULL};

    for (int i = 0; i < n; i++) {
        int e = setup(&models[i], argv[1 + 2 * i], argv[2 + 2 * i], models, i);
        if (e) return e;
        if (models[i].nsteps > nsteps) nsteps = models[i].nsteps;
    }
    for (int i = 0; i < n; i++) {
        Model *m = &models[i];
        char res[4096 + 32];
        snprintf(m->name, sizeof m->name, "c_host%d", i);
        if (m->fmi == 2) {
#ifdef _WIN32
            char uri[4096 + 32];
            snprintf(uri, sizeof uri, "file:///%s\\resources", m->dir);   /* C:\x -> file:///C:/x */
            for (char *p = uri; *p; p++) if (*p == '\\') *p = '/';
#else
            char uri[4096 + 32];
            snprintf(uri, sizeof uri, "file://%s/resources", m->dir);
#endif
            m->c = m->Instantiate2(m->name, fmi2CoSimulation, m->token, uri, &cb, fmi2False, fmi2True);
            if (!m->c) return die("fmi2Instantiate returned NULL");
        } else {
            snprintf(res, sizeof res, "%s" SEP "resources" SEP, m->dir);
            m->c = m->Instantiate3(m->name, m->token, res, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0,
                                   m->name, logger3, NULL);
            if (!m->c) return die("fmi3InstantiateCoSimulation returned NULL");
        }
    }
    for (int i = 0; i < n; i++) {
        Model *m = &models[i];
        if (m->fmi == 2) {
            CHECK(m->SetupExperiment2(m->c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "SetupExperiment")
            CHECK(m->EnterInitializationMode2(m->c), "EnterInitializationMode")
        } else {
            CHECK(m->EnterInitializationMode3(m->c, fmi3False, 0.0, 0.0, fmi3False, 0.0), "EnterInitializationMode")
        }
        if (m->np) CHECK(set_real(m, m->pvr, m->np, m->pval), m->fmi == 2 ? "SetReal" : "SetFloat64")
        CHECK(m->fmi == 2 ? (int)m->ExitInitializationMode2(m->c) : (int)m->ExitInitializationMode3(m->c),
              "ExitInitializationMode")
        CHECK(get_real(m), m->fmi == 2 ? "GetReal" : "GetFloat64")
        if (!m->stopped) print_outputs(i, m, "init");
    }
    for (int k = 0; k < nsteps; k++) {
        for (int i = 0; i < n; i++) {
            Model *m = &models[i];
            char what[32];
            if (m->stopped || k >= m->nsteps) continue;
            for (int j = 0; j < m->ni; j++)
                if (fscanf(m->spec, "%lf", &m->ival[j]) != 1) return die("bad SPEC rows");
            if (m->ni) CHECK(set_real(m, m->ivr, m->ni, m->ival), m->fmi == 2 ? "SetReal" : "SetFloat64")
            CHECK(do_step(m, k * m->dt), "DoStep")
            CHECK(get_real(m), m->fmi == 2 ? "GetReal" : "GetFloat64")
            snprintf(what, sizeof what, "step %d", k);
            if (!m->stopped) print_outputs(i, m, what);
        }
    }
    for (int i = 0; i < n; i++) {
        Model *m = &models[i];
        CHECK(m->fmi == 2 ? (int)m->Terminate2(m->c) : (int)m->Terminate3(m->c), "Terminate")
    }
    fflush(stdout);
    for (int i = 0; i < n; i++) {
        if (models[i].fmi == 2) models[i].FreeInstance2(models[i].c);
        else models[i].FreeInstance3(models[i].c);
        fclose(models[i].spec);
    }
    return rc;
}
