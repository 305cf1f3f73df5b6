/* fmi2_host.c: a minimal FMI 2.0 co-simulation host in plain C (no Python).
 *
 *   fmi2_host FMU SPEC [FMU SPEC ...]
 *
 * FMU is an .fmu file (extracted with `unzip` into a temporary folder) or an
 * already extracted folder.  The host reads modelIdentifier and guid from
 * modelDescription.xml, dlopens binaries/linux64/<modelIdentifier>.so,
 * instantiates, sets parameters in initialization mode, then per step sets the
 * inputs, calls fmi2DoStep and reads the outputs; finally terminate and free.
 * Several pairs run as several instances in one process, in lockstep (all
 * instantiated, then all initialised, then step k of each in turn), as a
 * co-simulation master would; the same FMU given twice is extracted and loaded
 * once (two instances of one binary).
 *
 * SPEC (whitespace separated numbers):
 *   dt nsteps
 *   np  vr value  ... (np pairs)     parameters, set between enter/exit init
 *   ni  vr ...                       inputs
 *   no  vr ...                       outputs
 *   nsteps rows of ni input values   (row k is set before doStep(k*dt, dt))
 * Output (stdout), each line prefixed by the instance's index i: "i init v..."
 * after exitInitializationMode, then "i step k v..." per step (%.17g, bit-exact),
 * or "i status CALL CODE" at the first call of that instance that returns worse
 * than fmi2Warning (that instance then stops, the others go on).
 * Exit code 0 when every call was made, 1 on a status stop, 2 on setup errors.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "fmi2FunctionTypes.h"

extern char **environ;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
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

static int die(const char *what)
{
    fprintf(stderr, "fmi2_host: %s\n", what);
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

/* value of the first attribute NAME="..." in XML (good enough for these two attributes) */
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

static int unzip_to(const char *fmu, const char *dir)
{
    char *argv[] = {"unzip", "-q", "-o", (char *)fmu, "-d", (char *)dir, NULL};
    pid_t pid;
    int st;
    if (posix_spawnp(&pid, "unzip", NULL, NULL, argv, environ) != 0) return 0;
    if (waitpid(pid, &st, 0) < 0) return 0;
    return WIFEXITED(st) && WEXITSTATUS(st) == 0;
}

typedef struct {
    char fmu[4096], dir[4096], id[256], guid[256];
    double dt;
    int nsteps, np, ni, no, stopped;
    fmi2ValueReference *pvr, *ivr, *ovr;
    fmi2Real *pval, *ival, *oval;
    FILE *spec;
    fmi2Component c;
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2SetRealTYPE *SetReal;
    fmi2GetRealTYPE *GetReal;
    fmi2DoStepTYPE *DoStep;
    fmi2GetVersionTYPE *GetVersion;
} Model;

static int setup(Model *m, const char *fmu, const char *specfile, const Model *prev, int nprev)
{
    char path[8192];
    struct stat st;
    snprintf(m->fmu, sizeof m->fmu, "%s", fmu);
    m->dir[0] = '\0';
    for (int j = 0; j < nprev; j++)  /* the same FMU again: one extraction, one binary */
        if (strcmp(prev[j].fmu, fmu) == 0) snprintf(m->dir, sizeof m->dir, "%s", prev[j].dir);
    if (m->dir[0]) {
    } else if (stat(fmu, &st) != 0) {
        return die("FMU not found");
    } else if (S_ISDIR(st.st_mode)) {
        if (!realpath(fmu, m->dir)) return die("realpath failed");
    } else {
        char tmpl[] = "/tmp/fmi2_host.XXXXXX";
        if (!mkdtemp(tmpl)) return die("mkdtemp failed");
        if (!unzip_to(fmu, tmpl)) return die("unzip failed");
        snprintf(m->dir, sizeof m->dir, "%s", tmpl);
    }

    snprintf(path, sizeof path, "%s/modelDescription.xml", m->dir);
    char *xml = read_file(path);
    if (!xml) return die("no modelDescription.xml");
    if (!xml_attr(xml, "modelIdentifier", m->id, sizeof m->id) || !xml_attr(xml, "guid", m->guid, sizeof m->guid))
        return die("modelIdentifier or guid missing");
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

    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", m->dir, m->id);
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) { fprintf(stderr, "fmi2_host: dlopen: %s\n", dlerror()); return 2; }
#define LOAD(name) m->name = (fmi2##name##TYPE *)dlsym(h, "fmi2" #name); \
    if (!m->name) return die("missing fmi2" #name);
    LOAD(Instantiate) LOAD(FreeInstance) LOAD(SetupExperiment) LOAD(EnterInitializationMode)
    LOAD(ExitInitializationMode) LOAD(Terminate) LOAD(SetReal) LOAD(GetReal) LOAD(DoStep)
    LOAD(GetVersion)
    if (strcmp(m->GetVersion(), "2.0") != 0) return die("not FMI 2.0");
    return 0;
}

static void print_outputs(int i, const Model *m, const char *what)
{
    printf("%d %s", i, what);
    for (int j = 0; j < m->no; j++) printf(" %.17g", m->oval[j]);
    printf("\n");
}

/* a call of instance i; on a status worse than fmi2Warning the instance stops */
#define CHECK(call, name) \
    if (!m->stopped) { fmi2Status s_ = (call); \
        if (s_ > fmi2Warning) { printf("%d status %s %d\n", i, name, (int)s_); m->stopped = 1; rc = 1; } }

int main(int argc, char **argv)
{
    if (argc < 3 || argc % 2 != 1) return die("usage: fmi2_host FMU SPEC [FMU SPEC ...]");
    int n = (argc - 1) / 2, rc = 0, nsteps = 0;
    Model *models = calloc((size_t)n, sizeof *models);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};

    for (int i = 0; i < n; i++) {
        int e = setup(&models[i], argv[1 + 2 * i], argv[2 + 2 * i], models, i);
        if (e) return e;
        if (models[i].nsteps > nsteps) nsteps = models[i].nsteps;
    }
    for (int i = 0; i < n; i++) {
        Model *m = &models[i];
        char uri[4096 + 32], name[32];
        snprintf(uri, sizeof uri, "file://%s/resources", m->dir);
        snprintf(name, sizeof name, "c_host%d", i);
        m->c = m->Instantiate(name, fmi2CoSimulation, m->guid, uri, &cb, fmi2False, fmi2True);
        if (!m->c) return die("fmi2Instantiate returned NULL");
    }
    for (int i = 0; i < n; i++) {
        Model *m = &models[i];
        CHECK(m->SetupExperiment(m->c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment")
        CHECK(m->EnterInitializationMode(m->c), "fmi2EnterInitializationMode")
        if (m->np) CHECK(m->SetReal(m->c, m->pvr, (size_t)m->np, m->pval), "fmi2SetReal")
        CHECK(m->ExitInitializationMode(m->c), "fmi2ExitInitializationMode")
        CHECK(m->GetReal(m->c, m->ovr, (size_t)m->no, m->oval), "fmi2GetReal")
        if (!m->stopped) print_outputs(i, m, "init");
    }
    for (int k = 0; k < nsteps; k++) {
        for (int i = 0; i < n; i++) {
            Model *m = &models[i];
            char what[32];
            if (m->stopped || k >= m->nsteps) continue;
            for (int j = 0; j < m->ni; j++)
                if (fscanf(m->spec, "%lf", &m->ival[j]) != 1) return die("bad SPEC rows");
            if (m->ni) CHECK(m->SetReal(m->c, m->ivr, (size_t)m->ni, m->ival), "fmi2SetReal")
            CHECK(m->DoStep(m->c, k * m->dt, m->dt, fmi2True), "fmi2DoStep")
            CHECK(m->GetReal(m->c, m->ovr, (size_t)m->no, m->oval), "fmi2GetReal")
            snprintf(what, sizeof what, "step %d", k);
            if (!m->stopped) print_outputs(i, m, what);
        }
    }
    for (int i = 0; i < n; i++) {
        Model *m = &models[i];
        CHECK(m->Terminate(m->c), "fmi2Terminate")
    }
    fflush(stdout);
    for (int i = 0; i < n; i++) {
        models[i].FreeInstance(models[i].c);
        fclose(models[i].spec);
    }
    return rc;
}
