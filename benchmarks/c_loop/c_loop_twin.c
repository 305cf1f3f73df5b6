/* c_loop_twin.c -- one C twin behind the loop's table (c_loop.h); compiled once per model
 * with -DTWIN=<Model> and the model's own renames of mk_setup, mk_step, mk_state_size. */
#include <stdlib.h>
#include <string.h>

#include "mk_model.h"
#include "c_loop.h"

#define CAT2(a, b) a##_##b
#define CAT(a, b) CAT2(a, b)

#define ROW(name, type, causality, start) {#name, offsetof(MkVars, name), type, causality},
static const MkVarInfo info[MK_N_VARIABLES] = {MK_VARIABLES(ROW)};
#undef ROW

static void starts(MkVars *v) {
#define START(name, type, causality, start) v->name = start;
    MK_VARIABLES(START)
#undef START
}

static int setup(void *v, void *s, double t0, char *err) {
    return mk_setup((MkVars *)v, (struct MkState *)s, t0, (MkError *)err);
}

static int step(void *v, void *s, double t, double h, char *err) {
    return mk_step((MkVars *)v, (struct MkState *)s, t, h, (MkError *)err);
}

static long find(const char *var, int *type) {
    for (int i = 0; i < MK_N_VARIABLES; i++)
        if (strcmp(info[i].name, var) == 0) {
            *type = (int)info[i].type;
            return (long)info[i].offset;
        }
    return -1;
}

void CAT(TWIN, twin)(LoopTwin *m) {
    m->v = calloc(1, sizeof(MkVars));
    m->s = calloc(1, mk_state_size + 1);
    starts((MkVars *)m->v);
    m->setup = setup;
    m->step = step;
    m->find = find;
}
