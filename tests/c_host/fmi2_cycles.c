/* fmi2_cycles.c: instantiate and free one FMI 2.0 co-simulation FMU many times in one process
 * (a memory check of an FMU's life cycle, without any host's own per-instance cost).
 *
 *   fmi2_cycles DIR MODEL_IDENTIFIER GUID N STEPS
 *
 * DIR is the extracted FMU. Each cycle: fmi2Instantiate, fmi2SetupExperiment(0),
 * fmi2EnterInitializationMode, fmi2ExitInitializationMode, STEPS x fmi2DoStep(k*0.01, 0.01),
 * fmi2Terminate, fmi2FreeInstance. Prints "cycle RSS_KiB" after cycles N/10 and N (Linux:
 * /proc/self/statm); exit 1 at the first failed call. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env; (void)name; (void)category;
    if (status > fmi2Warning) fprintf(stderr, "[%d] %s\n", (int)status, message);
}

static long rss_kib(void)
{
    long pages = 0, resident = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (!f) return -1;
    if (fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = -1;
    fclose(f);
    return resident * 4;
}

int main(int argc, char **argv)
{
    char lib[4096], uri[4200];
    void *h;
    long n, steps, i, k;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    if (argc != 6) {
        fprintf(stderr, "usage: fmi2_cycles DIR MODEL_IDENTIFIER GUID N STEPS\n");
        return 2;
    }
    n = atol(argv[4]);
    steps = atol(argv[5]);
    snprintf(lib, sizeof lib, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
    h = dlopen(lib, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        fprintf(stderr, "fmi2_cycles: %s\n", dlerror());
        return 2;
    }
    {
        fmi2InstantiateTYPE *inst = (fmi2InstantiateTYPE *)dlsym(h, "fmi2Instantiate");
        fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)dlsym(h, "fmi2SetupExperiment");
        fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)dlsym(h, "fmi2EnterInitializationMode");
        fmi2ExitInitializationModeTYPE *leave = (fmi2ExitInitializationModeTYPE *)dlsym(h, "fmi2ExitInitializationMode");
        fmi2DoStepTYPE *step = (fmi2DoStepTYPE *)dlsym(h, "fmi2DoStep");
        fmi2TerminateTYPE *term = (fmi2TerminateTYPE *)dlsym(h, "fmi2Terminate");
        fmi2FreeInstanceTYPE *fr = (fmi2FreeInstanceTYPE *)dlsym(h, "fmi2FreeInstance");
        for (i = 1; i <= n; i++) {
            fmi2Component c = inst("cycle", fmi2CoSimulation, argv[3], uri, &cb, fmi2False, fmi2False);
            if (!c || setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning || enter(c) > fmi2Warning ||
                leave(c) > fmi2Warning) {
                fprintf(stderr, "fmi2_cycles: cycle %ld: setup failed\n", i);
                return 1;
            }
            for (k = 0; k < steps; k++)
                if (step(c, (double)k * 0.01, 0.01, fmi2True) > fmi2Warning) {
                    fprintf(stderr, "fmi2_cycles: cycle %ld: fmi2DoStep failed\n", i);
                    return 1;
                }
            term(c);
            fr(c);
            if (i == n / 10 || i == n) printf("%ld %ld\n", i, rss_kib());
        }
    }
    dlclose(h);
    return 0;
}
