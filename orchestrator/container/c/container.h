/* container.h: the FMI-independent core of a container FMU (C99, no Python).
 *
 * A container holds inner FMUs (FMI 2.0 or 3.0 co-simulation binaries, extracted under its
 * resources/fmus/), described by resources/container.cfg (written by orchestrator/container),
 * and runs the orchestrator's plan of them (orchestrator/cexec) in host steps:
 *
 *   ct_new            read the configuration, load every inner binary, instantiate every instance
 *   ct_set / ct_get   the container's variables by value reference (parameters before
 *                     initialisation, exposed inputs at any time, outputs)
 *   ct_enter_init     (nothing inner yet: the parameters are still being set)
 *   ct_exit_init      the inner instances' setup and initialisation (the orchestrator's call order),
 *                     the executor created, the points at the start tick run
 *   ct_do_step(t, h)  every point with tick <= (t + h) * ticks_per_second (rounded down, within
 *                     1e-9 relative); afterwards each output is its instance's latest recorded row
 *                     at or before that tick
 *   ct_free           terminate and free every inner instance, close the libraries
 *
 * Statuses are the FMI ones (0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal). Every failure is
 * logged through the host's logger with the container call and, for an inner failure, the inner
 * instance and its call; nothing aborts the process.
 */
#ifndef ORCHESTRATOR_CONTAINER_H
#define ORCHESTRATOR_CONTAINER_H

#include <stddef.h>
#include <stdint.h>

#define CT_OK 0
#define CT_WARNING 1
#define CT_DISCARD 2
#define CT_ERROR 3
#define CT_FATAL 4

typedef struct ct_container ct_container;

/* the host's logger: status as above, category "logEvents" / "logStatusError" ... */
typedef void (*ct_log_fn)(void *env, int status, const char *category, const char *message);

/* NULL on failure, with the reason in err (also logged) */
ct_container *ct_new(const char *resources_dir, const char *instance_name, const char *token,
                     ct_log_fn log, void *env, int logging_on, char *err, size_t err_len);
void ct_free(ct_container *ct);

/* value access by the container's value references; kind 'r' (double), 'i' (int32), 'b' (0/1) */
int ct_set(ct_container *ct, const char *call, const unsigned vr[], size_t n, char kind, const double values[]);
int ct_get(ct_container *ct, const char *call, const unsigned vr[], size_t n, char kind, double values[]);

int ct_enter_init(ct_container *ct, const char *call, double start);
int ct_exit_init(ct_container *ct, const char *call);
int ct_do_step(ct_container *ct, const char *call, double t, double h, int *terminated);
int ct_terminate(ct_container *ct, const char *call);
int ct_reset(ct_container *ct, const char *call);

/* FMU states (between host steps after initialisation; every inner FMU's own state included) */
int ct_get_state(ct_container *ct, const char *call, void **state);
int ct_set_state(ct_container *ct, const char *call, void *state);
void ct_free_state(ct_container *ct, void **state);
int ct_serialized_size(ct_container *ct, const char *call, void *state, size_t *n);
int ct_serialize(ct_container *ct, const char *call, void *state, unsigned char *buf, size_t n);
int ct_deserialize(ct_container *ct, const char *call, const unsigned char *buf, size_t n, void **state);

/* status queries */
double ct_last_time(const ct_container *ct);
int ct_terminated(const ct_container *ct);

/* the executor's row hook (container_exec.c calls it): instance index, the row's tick, its values
 * in the order of the instance's recorded variables */
void ct_row(ct_container *ct, int inst, int64_t tick, const double *values);

#endif
