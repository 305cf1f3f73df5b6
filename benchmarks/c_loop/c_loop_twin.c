/* c_loop_twin.c -- one C twin behind the loop's table (c_loop.h); compiled once per model
 * with -DTWIN=<Model> and the model's own renames of qf_setup, qf_step, qf_state_size. */
#include <stdlib.h>
#include <string.h>

#include "quadfmu_model.h"
#include "c_loop.h"

#define CAT2(a, b) a##_##b
#define CAT(a, b) CAT2(a, b)

#define ROW(name, type, causality, start) {#name, offsetof(QfVars, name), type, causality},
static const QfVarInfo info[QF_N_VARIABLES] = {QF_VARIABLES(ROW)};
#undef ROW

static void starts(QfVars *v) {
#define START(name, type, causality, start) v->name = start;
    QF_VARIABLES(START)
#undef START
}

static int setup(void *v, void *s, double t0, char *err) {
    return qf_setup((QfVars *)v, (struct QfState *)s, t0, (QfError *)err);
}

static int step(void *v, void *s, double t, double h, char *err) {
    return qf_step((QfVars *)v, (struct QfState *)s, t, h, (QfError *)err);
}

static long find(const char *var, int *type) {
    for (int i = 0; i < QF_N_VARIABLES; i++)
        if (strcmp(info[i].name, var) == 0) {
            *type = (int)info[i].type;
            return (long)info[i].offset;
        }
    return -1;
}

void CAT(TWIN, twin)(LoopTwin *m) {
    m->v = calloc(1, sizeof(QfVars));
    m->s = calloc(1, qf_state_size + 1);
    starts((QfVars *)m->v);
    m->setup = setup;
    m->step = step;
    m->find = find;
}
