/* container_exec.h: the container's binding to the orchestrator's C executor (orchestrator/cexec):
 * the plan in resources/container.cfg run against the inner instances of container_inner.c. */
#ifndef ORCHESTRATOR_CONTAINER_EXEC_H
#define ORCHESTRATOR_CONTAINER_EXEC_H

#include "container_inner.h"

/* at instantiation: the executor of ct->plan (each inner instance's t0 set); 0 with the reason in err
 * if the plan does not fit the instances */
int cte_create(struct ct_container *ct, char *err, size_t n);
/* after the inner instances are initialised: their outputs read (the links' first values) */
int cte_start(struct ct_container *ct);
/* every point with tick <= tick; rows go to ct_row. CT_DISCARD with ct->ended set: the schedule
 * ended the simulation (ct->last_error says why); CT_ERROR / CT_DISCARD otherwise: an inner failure,
 * ct->last_error names the instance and its call */
int cte_run_until(struct ct_container *ct, int64_t tick);
void cte_free(struct ct_container *ct);
/* the executor's part of an FMU state (between two host steps): bytes; 0 or -1 */
size_t cte_state_size(struct ct_container *ct);
int cte_state_save(struct ct_container *ct, unsigned char *buf, size_t n);
int cte_state_load(struct ct_container *ct, const unsigned char *buf, size_t n);

#endif
