/* c_loop.h -- the C single loop's view of one C twin (benchmarks/c_loop.py builds it).
 * c_loop_twin.c implements it once per model: each twin defines the same mk_setup /
 * mk_step / mk_state_size and its own MkVars, so each is compiled in its own objects with
 * those names renamed (-Dqf_setup=<Model>_qf_setup ...) and reached through this table. */
#ifndef C_LOOP_H
#define C_LOOP_H

#include <stddef.h>

typedef struct LoopTwin {
    void *v;                                   /* the model's MkVars, start values set */
    void *s;                                   /* its struct MkState, zeroed */
    int (*setup)(void *v, void *s, double t0, char *err);
    int (*step)(void *v, void *s, double t, double h, char *err);
    long (*find)(const char *var, int *type);  /* offset of a variable in MkVars, or -1 */
} LoopTwin;

#define LOOP_ERROR_SIZE 1024   /* MK_ERROR_SIZE */

#endif
