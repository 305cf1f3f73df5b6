/* c_loop.c -- the C single loop of a single-rate closed loop of the project's C twins
 * (the peer of the native flavour in benchmarks/peers.py; benchmarks/c_loop.py builds and runs it).
 *
 *   c_loop STEPS RATE REPS  I inst Model ...  P inst var value ...  C src var dst var ...  R inst var ...
 *
 * I: the instances in the order they step at each point (the orchestrator's Gauss-Seidel
 * order: the discrete ones in dataflow order, then the continuous plant); P: start values;
 * C: connections (zero delay: the consumer copies the producer's current value right before
 * its own step); R: values printed after the last step.  Every instance steps at every point
 * t = k / RATE, k = 0 .. STEPS-1, with h = 1 / RATE (the same two doubles the orchestrator
 * passes).  What it leaves out: FMI, recording, stop conditions, the non-finite check, delays,
 * several rates.  Prints one line per repetition: the loop's CPU time in seconds (setup
 * excluded), then the R values (%.17g). */
#define _POSIX_C_SOURCE 199309L   /* clock_gettime under -std=c99 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "c_loop.h"

#define X(n) void n##_twin(LoopTwin *);
TWINS
#undef X
static const struct { const char *name; void (*make)(LoopTwin *); } REGISTRY[] = {
#define X(n) {#n, n##_twin},
    TWINS
#undef X
};

#define MAX_INST 16
#define MAX_CONN 256

typedef struct { const char *name, *model; LoopTwin m; int n_in; double *src[MAX_CONN], *dst[MAX_CONN]; } Inst;

static Inst insts[MAX_INST];
static int n_inst;

static Inst *inst_of(const char *name) {
    for (int i = 0; i < n_inst; i++)
        if (strcmp(insts[i].name, name) == 0) return &insts[i];
    fprintf(stderr, "c_loop: unknown instance %s\n", name);
    exit(2);
}

static void *field(Inst *I, const char *var, int *type) {
    long off = I->m.find(var, type);
    if (off < 0) {
        fprintf(stderr, "c_loop: %s (%s) has no variable %s\n", I->name, I->model, var);
        exit(2);
    }
    return (char *)I->m.v + off;
}

static double cpu_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static void make(Inst *I) {
    for (size_t r = 0; r < sizeof REGISTRY / sizeof REGISTRY[0]; r++)
        if (strcmp(REGISTRY[r].name, I->model) == 0) {
            REGISTRY[r].make(&I->m);
            return;
        }
    fprintf(stderr, "c_loop: no twin %s\n", I->model);
    exit(2);
}

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: c_loop STEPS RATE REPS I inst Model ... P inst var value ... C src var dst var ... R inst var ...\n");
        return 2;
    }
    long steps = atol(argv[1]);
    long rate = atol(argv[2]);
    int reps = atoi(argv[3]);
    for (int a = 4; a < argc; a++)
        if (strcmp(argv[a], "I") == 0 && a + 2 < argc && n_inst < MAX_INST) {
            insts[n_inst].name = argv[a + 1];
            insts[n_inst].model = argv[a + 2];
            n_inst++;
            a += 2;
        }
    char err[LOOP_ERROR_SIZE];
    for (int rep = 0; rep < reps; rep++) {
        for (int i = 0; i < n_inst; i++) {
            make(&insts[i]);
            insts[i].n_in = 0;
        }
        int nr = 0;
        double *report[MAX_CONN];
        for (int a = 4; a < argc; a++) {
            int type;
            if (strcmp(argv[a], "I") == 0) {
                a += 2;
            } else if (strcmp(argv[a], "P") == 0) {
                void *p = field(inst_of(argv[a + 1]), argv[a + 2], &type);
                double x = strtod(argv[a + 3], NULL);
                if (type == 0) *(double *)p = x; else *(int *)p = (int)x;
                a += 3;
            } else if (strcmp(argv[a], "C") == 0) {
                Inst *P = inst_of(argv[a + 1]), *D = inst_of(argv[a + 3]);
                D->src[D->n_in] = field(P, argv[a + 2], &type);
                D->dst[D->n_in] = field(D, argv[a + 4], &type);
                D->n_in++;
                a += 4;
            } else if (strcmp(argv[a], "R") == 0) {
                report[nr++] = field(inst_of(argv[a + 1]), argv[a + 2], &type);
                a += 2;
            }
        }
        for (int i = 0; i < n_inst; i++)
            if (insts[i].m.setup(insts[i].m.v, insts[i].m.s, 0.0, err)) {
                fprintf(stderr, "c_loop: %s: %s\n", insts[i].name, err);
                return 1;
            }
        const double h = 1.0 / (double)rate;
        double c0 = cpu_now();
        for (long k = 0; k < steps; k++) {
            const double t = (double)k / (double)rate;
            for (int i = 0; i < n_inst; i++) {
                Inst *I = &insts[i];
                for (int j = 0; j < I->n_in; j++) *I->dst[j] = *I->src[j];
                if (I->m.step(I->m.v, I->m.s, t, h, err)) {
                    fprintf(stderr, "c_loop: %s: step at t = %.17g failed: %s\n", I->name, t, err);
                    return 1;
                }
            }
        }
        double c1 = cpu_now();
        printf("%.9f", c1 - c0);
        for (int r = 0; r < nr; r++) printf(" %.17g", *report[r]);
        printf("\n");
        for (int i = 0; i < n_inst; i++) {
            free(insts[i].m.v);
            free(insts[i].m.s);
        }
    }
    return 0;
}
