/* fmi2_host.c: a minimal FMI 2.0 co-simulation host in plain C (no Python).
 *
 *   fmi2_host FMU SPEC
 *
 * FMU is an .fmu file (extracted with `unzip` into a temporary folder) or an
 * already extracted folder.  The host reads modelIdentifier and guid from
 * modelDescription.xml, dlopens binaries/linux64/<modelIdentifier>.so,
 * instantiates, sets parameters in initialization mode, then per step sets the
 * inputs, calls fmi2DoStep and reads the outputs; finally terminate and free.
 *
 * SPEC (whitespace separated numbers):
 *   dt nsteps
 *   np  vr value  ... (np pairs)     parameters, set between enter/exit init
 *   ni  vr ...                       inputs
 *   no  vr ...                       outputs
 *   nsteps rows of ni input values   (row k is set before doStep(k*dt, dt))
 * Output (stdout): one line "init v..." after exitInitializationMode, then one
 * line "step k v..." per step (%.17g, bit-exact), or "status CALL CODE" at the
 * first call that returns worse than fmi2Warning (then the host stops).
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

#define CHECK(call, name) \
    do { fmi2Status s_ = (call); \
         if (s_ > fmi2Warning) { printf("status %s %d\n", name, (int)s_); rc = 1; goto done; } } while (0)

int main(int argc, char **argv)
{
    if (argc != 3) return die("usage: fmi2_host FMU SPEC");
    char dir[4096], path[8192], id[256], guid[256];
    struct stat st;
    if (stat(argv[1], &st) != 0) return die("FMU not found");
    if (S_ISDIR(st.st_mode)) {
        if (!realpath(argv[1], dir)) return die("realpath failed");
    } else {
        char tmpl[] = "/tmp/fmi2_host.XXXXXX";
        if (!mkdtemp(tmpl)) return die("mkdtemp failed");
        if (!unzip_to(argv[1], tmpl)) return die("unzip failed");
        snprintf(dir, sizeof dir, "%s", tmpl);
    }

    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    char *xml = read_file(path);
    if (!xml) return die("no modelDescription.xml");
    if (!xml_attr(xml, "modelIdentifier", id, sizeof id) || !xml_attr(xml, "guid", guid, sizeof guid))
        return die("modelIdentifier or guid missing");
    free(xml);

    FILE *spec = fopen(argv[2], "r");
    if (!spec) return die("cannot open SPEC");
    double dt;
    int nsteps, np, ni, no;
    if (fscanf(spec, "%lf %d %d", &dt, &nsteps, &np) != 3) return die("bad SPEC header");
    fmi2ValueReference *pvr = calloc((size_t)np + 1, sizeof *pvr);
    fmi2Real *pval = calloc((size_t)np + 1, sizeof *pval);
    for (int i = 0; i < np; i++)
        if (fscanf(spec, "%u %lf", &pvr[i], &pval[i]) != 2) return die("bad SPEC parameters");
    if (fscanf(spec, "%d", &ni) != 1) return die("bad SPEC inputs");
    fmi2ValueReference *ivr = calloc((size_t)ni + 1, sizeof *ivr);
    fmi2Real *ival = calloc((size_t)ni + 1, sizeof *ival);
    for (int i = 0; i < ni; i++)
        if (fscanf(spec, "%u", &ivr[i]) != 1) return die("bad SPEC inputs");
    if (fscanf(spec, "%d", &no) != 1) return die("bad SPEC outputs");
    fmi2ValueReference *ovr = calloc((size_t)no + 1, sizeof *ovr);
    fmi2Real *oval = calloc((size_t)no + 1, sizeof *oval);
    for (int i = 0; i < no; i++)
        if (fscanf(spec, "%u", &ovr[i]) != 1) return die("bad SPEC outputs");

    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) { fprintf(stderr, "fmi2_host: dlopen: %s\n", dlerror()); return 2; }
#define LOAD(name) fmi2##name##TYPE *name = (fmi2##name##TYPE *)dlsym(h, "fmi2" #name); \
    if (!name) return die("missing fmi2" #name);
    LOAD(Instantiate) LOAD(FreeInstance) LOAD(SetupExperiment) LOAD(EnterInitializationMode)
    LOAD(ExitInitializationMode) LOAD(Terminate) LOAD(SetReal) LOAD(GetReal) LOAD(DoStep)
    LOAD(GetVersion)
    if (strcmp(GetVersion(), "2.0") != 0) return die("not FMI 2.0");

    char uri[4096 + 32];
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = Instantiate("c_host", fmi2CoSimulation, guid, uri, &cb, fmi2False, fmi2True);
    if (!c) return die("fmi2Instantiate returned NULL");

    int rc = 0;
    CHECK(SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    CHECK(EnterInitializationMode(c), "fmi2EnterInitializationMode");
    if (np) CHECK(SetReal(c, pvr, (size_t)np, pval), "fmi2SetReal");
    CHECK(ExitInitializationMode(c), "fmi2ExitInitializationMode");
    CHECK(GetReal(c, ovr, (size_t)no, oval), "fmi2GetReal");
    printf("init");
    for (int i = 0; i < no; i++) printf(" %.17g", oval[i]);
    printf("\n");
    for (int k = 0; k < nsteps; k++) {
        for (int i = 0; i < ni; i++)
            if (fscanf(spec, "%lf", &ival[i]) != 1) { rc = die("bad SPEC rows"); goto done; }
        if (ni) CHECK(SetReal(c, ivr, (size_t)ni, ival), "fmi2SetReal");
        CHECK(DoStep(c, k * dt, dt, fmi2True), "fmi2DoStep");
        CHECK(GetReal(c, ovr, (size_t)no, oval), "fmi2GetReal");
        printf("step %d", k);
        for (int i = 0; i < no; i++) printf(" %.17g", oval[i]);
        printf("\n");
    }
    CHECK(Terminate(c), "fmi2Terminate");
done:
    fflush(stdout);
    FreeInstance(c);
    fclose(spec);
    return rc;
}
