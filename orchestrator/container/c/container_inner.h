/* container_inner.h: the container's internal state and its inner FMU instances (loaded with
 * dlopen / LoadLibrary, driven through their FMI 2.0 or 3.0 functions). Internal to
 * container.c, container_inner.c and container_exec.c. */
#ifndef ORCHESTRATOR_CONTAINER_INNER_H
#define ORCHESTRATOR_CONTAINER_INNER_H

#include "container.h"
#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#define CT_NPEND 4

enum { CT_INSTANTIATED = 1, CT_INIT, CT_STEPPING, CT_ENDED, CT_FAILED, CT_TERMINATED };

typedef struct ct_var {
    char name[256];
    char kind;           /* 'o' output, 'p' parameter, 'l' link delay/jitter, 'i' exposed input, 'n' init value */
    char type;           /* the container's type: 'r' Real, 'i' Integer, 'b' Boolean */
    char inner_type[16]; /* the inner variable's type name (Real, Float64, Int32, Enumeration, Boolean, ...) */
    int inst;            /* the inner instance (index) */
    unsigned inner_vr;
    int col;             /* outputs: the column in the instance's recorded row */
    int set;             /* set at export or by the host: applied in initialisation */
    double value, start;
} ct_var;

typedef struct ct_inner {
    struct ct_container *ct;
    char name[256], model_identifier[256], token[512], dir[1024];
    int fmi;
    double t0;           /* its own start: the scenario's start, plus its phase if discrete */
    int n_errors;        /* errors it logged */
    void *lib;
    void *comp;
    int instantiated, initialized, fatal;
    fmi2CallbackFunctions cb2;
    /* FMI 2.0 */
    fmi2InstantiateTYPE *instantiate2;
    fmi2FreeInstanceTYPE *free2;
    fmi2SetupExperimentTYPE *setup2;
    fmi2EnterInitializationModeTYPE *enter_init2;
    fmi2ExitInitializationModeTYPE *exit_init2;
    fmi2TerminateTYPE *terminate2;
    fmi2SetRealTYPE *set_real2;
    fmi2SetIntegerTYPE *set_int2;
    fmi2SetBooleanTYPE *set_bool2;
    fmi2GetRealTYPE *get_real2;
    fmi2GetIntegerTYPE *get_int2;
    fmi2GetBooleanTYPE *get_bool2;
    fmi2DoStepTYPE *do_step2;
    fmi2GetBooleanStatusTYPE *get_bool_status2;
    fmi2GetRealStatusTYPE *get_real_status2;
    fmi2GetFMUstateTYPE *get_state2;
    fmi2SetFMUstateTYPE *set_state2;
    fmi2FreeFMUstateTYPE *free_state2;
    fmi2SerializedFMUstateSizeTYPE *state_size2;
    fmi2SerializeFMUstateTYPE *serialize2;
    fmi2DeSerializeFMUstateTYPE *deserialize2;
    /* FMI 3.0 */
    fmi3InstantiateCoSimulationTYPE *instantiate3;
    fmi3FreeInstanceTYPE *free3;
    fmi3EnterInitializationModeTYPE *enter_init3;
    fmi3ExitInitializationModeTYPE *exit_init3;
    fmi3TerminateTYPE *terminate3;
    fmi3SetFloat64TYPE *set_f64;
    fmi3SetFloat32TYPE *set_f32;
    fmi3SetInt8TYPE *set_i8;
    fmi3SetUInt8TYPE *set_u8;
    fmi3SetInt16TYPE *set_i16;
    fmi3SetUInt16TYPE *set_u16;
    fmi3SetInt32TYPE *set_i32;
    fmi3SetInt64TYPE *set_i64;
    fmi3SetBooleanTYPE *set_b3;
    fmi3GetFloat64TYPE *get_f64;
    fmi3GetFloat32TYPE *get_f32;
    fmi3GetInt8TYPE *get_i8;
    fmi3GetUInt8TYPE *get_u8;
    fmi3GetInt16TYPE *get_i16;
    fmi3GetUInt16TYPE *get_u16;
    fmi3GetInt32TYPE *get_i32;
    fmi3GetInt64TYPE *get_i64;
    fmi3GetBooleanTYPE *get_b3;
    fmi3DoStepTYPE *do_step3;
    fmi3GetFMUStateTYPE *get_state3;
    fmi3SetFMUStateTYPE *set_state3;
    fmi3FreeFMUStateTYPE *free_state3;
    fmi3SerializedFMUStateSizeTYPE *state_size3;
    fmi3SerializeFMUStateTYPE *serialize3;
    fmi3DeserializeFMUStateTYPE *deserialize3;
    /* the latest recorded row at or before the host time, and rows stamped later */
    int n_rec;
    double *cur;
    double *pend;
    int64_t pend_tick[CT_NPEND];
    int n_pend;
    char last_message[1024];
} ct_inner;

struct ct_container {
    char name[256];
    char resources[4096];
    char expected_token[512];
    ct_log_fn log;
    void *env;
    int logging_on;
    int state;
    int ended;            /* the schedule ended the simulation (a stop condition, an inner FMU's request) */
    char *cfg_text;
    int64_t base, start_tick, stop_tick, target_tick;
    double host_time;
    int n_inner;
    ct_inner *inner;
    int n_vars;
    ct_var *vars;
    int n_init;
    ct_var *init;
    const char *plan;
    size_t plan_len;
    void *exec;           /* the executor (container_exec.c) */
    char last_error[2048];
};

/* the configuration's tokens (whitespace separated, %XX escapes) */
typedef struct {
    char *p;
} cfg_reader;
int ct_token(cfg_reader *r, char *out, size_t n);
int ct_tok_long(cfg_reader *r, long long *v);
int ct_tok_double(cfg_reader *r, double *v);
int ct_expect(cfg_reader *r, const char *word);

void ct_logf(struct ct_container *ct, int status, const char *fmt, ...);
void ct_fail(struct ct_container *ct, const char *fmt, ...);
const char *ct_num(double x, char *buf, size_t n);
void ct_take_rows(struct ct_container *ct, int64_t tick);

int ct_inner_load(ct_inner *in, char *err, size_t n);
int ct_inner_instantiate(ct_inner *in, char *err, size_t n);
int ct_inner_initialize(ct_inner *in, double start);   /* setup, enter init, values, exit init, first outputs */
int ct_inner_set(ct_inner *in, const ct_var *x, const char *call);
void ct_inner_free(ct_inner *in);
/* an inner FMU state (FMI 2.0 fmi2FMUstate / FMI 3.0 fmi3FMUState): the inner status, or CT_ERROR
 * (logged by the caller from last_error) when the inner FMU lacks the function */
int ct_inner_get_state(ct_inner *in, void **state);
int ct_inner_set_state(ct_inner *in, void *state);
void ct_inner_free_state(ct_inner *in, void **state);
int ct_inner_state_size(ct_inner *in, void *state, size_t *n);
int ct_inner_serialize(ct_inner *in, void *state, unsigned char *buf, size_t n);
int ct_inner_deserialize(ct_inner *in, const unsigned char *buf, size_t n, void **state);

#endif
