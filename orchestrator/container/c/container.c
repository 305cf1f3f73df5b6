/* container.c: the FMI-independent core of a container FMU (see container.h).
 * Portable C99: dlopen on POSIX, LoadLibrary on Windows. */
#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 200809L
#endif
#include "container.h"
#include "container_exec.h"
#include "container_inner.h"

#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------ logging */

void ct_logf(ct_container *ct, int status, const char *fmt, ...)
{
    char buf[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (status >= CT_DISCARD)
        snprintf(ct->last_error, sizeof ct->last_error, "%s", buf);
    if (ct->log && (ct->logging_on || status >= CT_WARNING))
        ct->log(ct->env, status, status >= CT_ERROR ? "logStatusError" :
                status >= CT_WARNING ? "logStatusWarning" : "logEvents", buf);
}

/* the reason of a failure, kept for the host call that reports it (not logged here) */
void ct_fail(ct_container *ct, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(ct->last_error, sizeof ct->last_error, fmt, ap);
    va_end(ap);
}

/* a double as its shortest round-trip text (Python's repr), in buf */
const char *ct_num(double x, char *buf, size_t n)
{
    int p;
    for (p = 15; p <= 17; p++) {
        snprintf(buf, n, "%.*g", p, x);
        if (strtod(buf, NULL) == x) break;
    }
    return buf;
}

/* ------------------------------------------------------------------ configuration */

int ct_token(cfg_reader *r, char *out, size_t n)
{
    size_t k = 0;
    while (*r->p == ' ' || *r->p == '\n' || *r->p == '\r' || *r->p == '\t') r->p++;
    if (!*r->p) return 0;
    while (*r->p && *r->p != ' ' && *r->p != '\n' && *r->p != '\r' && *r->p != '\t') {
        char c = *r->p++;
        if (c == '%' && r->p[0] && r->p[1]) {   /* %XX: a byte written in hex */
            char hex[3] = {r->p[0], r->p[1], 0};
            c = (char)strtol(hex, NULL, 16);
            r->p += 2;
        }
        if (k + 1 < n) out[k++] = c;
        else return 0;
    }
    out[k] = 0;
    return 1;
}

int ct_tok_long(cfg_reader *r, long long *v)
{
    char t[64], *end;
    if (!ct_token(r, t, sizeof t)) return 0;
    *v = strtoll(t, &end, 10);
    return *end == 0;
}

int ct_tok_double(cfg_reader *r, double *v)
{
    char t[64], *end;
    if (!ct_token(r, t, sizeof t)) return 0;
    *v = strtod(t, &end);
    if (*end == '.') {   /* a host's locale with another decimal point */
        char *dot = strchr(t, '.');
        *dot = *localeconv()->decimal_point;
        *v = strtod(t, &end);
    }
    return *end == 0;
}

int ct_expect(cfg_reader *r, const char *word)
{
    char t[64];
    return ct_token(r, t, sizeof t) && strcmp(t, word) == 0;
}

static char *read_all(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    char *buf;
    long n;
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        return NULL;
    }
    buf = (char *)malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    if (buf) {
        buf[n] = 0;
        if (len) *len = (size_t)n;
    }
    return buf;
}

/* a relative path inside resources/: no absolute path, no "..", no drive, no backslash escape */
static int path_inside(const char *rel)
{
    const char *s = rel;
    if (!*rel || rel[0] == '/' || rel[0] == '\\' || strchr(rel, ':')) return 0;
    while (*s) {
        const char *e = s;
        while (*e && *e != '/' && *e != '\\') e++;
        if (e - s == 2 && s[0] == '.' && s[1] == '.') return 0;
        s = *e ? e + 1 : e;
    }
    return 1;
}

static int parse_instances(ct_container *ct, cfg_reader *r, char *err, size_t n)
{
    long long count, v;
    int i;
    if (!ct_expect(r, "instances") || !ct_tok_long(r, &count) || count <= 0 || count > 100000) {
        snprintf(err, n, "container.cfg: bad 'instances' line");
        return 0;
    }
    ct->n_inner = (int)count;
    ct->inner = (ct_inner *)calloc((size_t)count, sizeof(ct_inner));
    if (!ct->inner) return 0;
    for (i = 0; i < ct->n_inner; i++) {
        ct_inner *in = &ct->inner[i];
        in->ct = ct;
        if (!ct_token(r, in->name, sizeof in->name) || !ct_tok_long(r, &v) ||
            !ct_token(r, in->model_identifier, sizeof in->model_identifier) ||
            !ct_token(r, in->token, sizeof in->token) || !ct_token(r, in->dir, sizeof in->dir)) {
            snprintf(err, n, "container.cfg: bad instance line %d", i + 1);
            return 0;
        }
        in->fmi = (int)v;
        if (!path_inside(in->dir)) {
            snprintf(err, n, "container.cfg: instance %s: folder '%s' is not inside resources/", in->name, in->dir);
            return 0;
        }
    }
    return 1;
}

static int parse_variables(ct_container *ct, cfg_reader *r, char *err, size_t n)
{
    long long count, v;
    int i;
    if (!ct_expect(r, "variables") || !ct_tok_long(r, &count) || count < 0 || count > 10000000) {
        snprintf(err, n, "container.cfg: bad 'variables' line");
        return 0;
    }
    ct->n_vars = (int)count;
    ct->vars = (ct_var *)calloc((size_t)count + 1, sizeof(ct_var));
    for (i = 0; i < ct->n_vars; i++) {
        ct_var *x = &ct->vars[i];
        char kind[8], type[8];
        long long vr, inst, ivr, col, set;
        if (!ct_tok_long(r, &vr) || !ct_token(r, kind, sizeof kind) || !ct_token(r, type, sizeof type) ||
            !ct_tok_long(r, &inst) || !ct_tok_long(r, &ivr) || !ct_token(r, x->inner_type, sizeof x->inner_type) ||
            !ct_tok_long(r, &col) || !ct_tok_double(r, &x->value) || !ct_tok_long(r, &set) ||
            !ct_token(r, x->name, sizeof x->name) || vr != i + 1 || inst < 0 || inst >= ct->n_inner) {
            snprintf(err, n, "container.cfg: bad variable line %d", i + 1);
            return 0;
        }
        x->kind = kind[0];
        x->type = type[0];
        x->inst = (int)inst;
        x->inner_vr = (unsigned)ivr;
        x->col = (int)col;
        x->set = (int)set;
        x->start = x->value;
        if (x->kind == 'o') ct->inner[x->inst].n_rec++;
    }
    if (!ct_expect(r, "init") || !ct_tok_long(r, &v) || v < 0) {
        snprintf(err, n, "container.cfg: bad 'init' line");
        return 0;
    }
    ct->n_init = (int)v;
    ct->init = (ct_var *)calloc((size_t)v + 1, sizeof(ct_var));
    for (i = 0; i < ct->n_init; i++) {
        ct_var *x = &ct->init[i];
        long long inst, ivr;
        if (!ct_tok_long(r, &inst) || !ct_tok_long(r, &ivr) || !ct_token(r, x->inner_type, sizeof x->inner_type) ||
            !ct_tok_double(r, &x->value) || inst < 0 || inst >= ct->n_inner) {
            snprintf(err, n, "container.cfg: bad init line %d", i + 1);
            return 0;
        }
        x->kind = 'n';
        x->inst = (int)inst;
        x->inner_vr = (unsigned)ivr;
        x->set = 1;
    }
    return 1;
}

static int parse_config(ct_container *ct, char *text, char *err, size_t n)
{
    cfg_reader r;
    long long v, base, t0, t1, plen;
    char token[512];
    r.p = text;
    if (!ct_expect(&r, "orchestrator-container") || !ct_tok_long(&r, &v) || v != 1) {
        snprintf(err, n, "container.cfg: not a version 1 container configuration");
        return 0;
    }
    if (!ct_expect(&r, "token") || !ct_token(&r, token, sizeof token)) {
        snprintf(err, n, "container.cfg: no token");
        return 0;
    }
    if (ct->expected_token[0] && strcmp(token, ct->expected_token) != 0) {
        snprintf(err, n, "instantiation token '%s' is not this container's ('%s'): the modelDescription.xml "
                 "and resources/container.cfg do not belong together", ct->expected_token, token);
        return 0;
    }
    if (!ct_expect(&r, "time") || !ct_tok_long(&r, &base) || !ct_tok_long(&r, &t0) || !ct_tok_long(&r, &t1) || base <= 0) {
        snprintf(err, n, "container.cfg: bad 'time' line");
        return 0;
    }
    ct->base = base;
    ct->start_tick = t0;
    ct->stop_tick = t1;
    if (!parse_instances(ct, &r, err, n) || !parse_variables(ct, &r, err, n)) return 0;
    if (!ct_expect(&r, "plan") || !ct_tok_long(&r, &plen) || plen < 0) {
        snprintf(err, n, "container.cfg: bad 'plan' line");
        return 0;
    }
    if (*r.p) r.p++;     /* the one separator after the length */
    if ((long long)strlen(r.p) < plen) {
        snprintf(err, n, "container.cfg: the plan is truncated");
        return 0;
    }
    ct->plan = r.p;
    ct->plan_len = (size_t)plen;
    return 1;
}

/* ------------------------------------------------------------------ life cycle */

ct_container *ct_new(const char *resources_dir, const char *instance_name, const char *token,
                     ct_log_fn log, void *env, int logging_on, char *err, size_t err_len)
{
    char path[4096];
    ct_container *ct = (ct_container *)calloc(1, sizeof(ct_container));
    int i;
    if (!ct) {
        snprintf(err, err_len, "out of memory");
        return NULL;
    }
    ct->log = log;
    ct->env = env;
    ct->logging_on = logging_on;
    snprintf(ct->name, sizeof ct->name, "%s", instance_name ? instance_name : "container");
    snprintf(ct->resources, sizeof ct->resources, "%s", resources_dir);
    snprintf(ct->expected_token, sizeof ct->expected_token, "%s", token ? token : "");
    snprintf(path, sizeof path, "%s/container.cfg", resources_dir);
    ct->cfg_text = read_all(path, NULL);
    if (!ct->cfg_text) {
        snprintf(err, err_len, "cannot read %s (the container's configuration)", path);
        goto fail;
    }
    if (!parse_config(ct, ct->cfg_text, err, err_len)) goto fail;
    if (!cte_create(ct, err, err_len)) goto fail;
    for (i = 0; i < ct->n_inner; i++) {
        ct_inner *in = &ct->inner[i];
        in->cur = (double *)calloc((size_t)in->n_rec + 1, sizeof(double));
        in->pend = (double *)calloc((size_t)(in->n_rec + 1) * CT_NPEND, sizeof(double));
        if (!in->cur || !in->pend || !ct_inner_load(in, err, err_len) || !ct_inner_instantiate(in, err, err_len))
            goto fail;
    }
    ct->state = CT_INSTANTIATED;
    return ct;
fail:
    if (log) log(env, CT_ERROR, "logStatusError", err);
    ct_free(ct);
    return NULL;
}

void ct_free(ct_container *ct)
{
    int i;
    if (!ct) return;
    cte_free(ct);
    for (i = 0; ct->inner && i < ct->n_inner; i++) {
        ct_inner_free(&ct->inner[i]);
        free(ct->inner[i].cur);
        free(ct->inner[i].pend);
    }
    free(ct->inner);
    free(ct->vars);
    free(ct->init);
    free(ct->cfg_text);
    free(ct);
}

static ct_var *var_of(ct_container *ct, unsigned vr)
{
    return (vr >= 1 && vr <= (unsigned)ct->n_vars) ? &ct->vars[vr - 1] : NULL;
}

static int kind_ok(const ct_var *x, char kind)
{
    return x->type == kind;
}

int ct_set(ct_container *ct, const char *call, const unsigned vr[], size_t n, char kind, const double values[])
{
    size_t k;
    for (k = 0; k < n; k++) {
        ct_var *x = var_of(ct, vr[k]);
        if (!x || !kind_ok(x, kind)) {
            ct_logf(ct, CT_ERROR, "%s: value reference %u is not a %s variable of this container", call, vr[k],
                    kind == 'r' ? "Real" : kind == 'i' ? "Integer" : "Boolean");
            return CT_ERROR;
        }
        if (x->kind == 'o') {
            ct_logf(ct, CT_ERROR, "%s: %s is an output; it cannot be set", call, x->name);
            return CT_ERROR;
        }
        if (x->kind == 'l' && values[k] != x->start) {
            ct_logf(ct, CT_ERROR, "%s: %s = %.17g: a link's delay and jitter are fixed when the container is "
                    "exported (%.17g here); fix: export it again with --set for this connection", call, x->name,
                    values[k], x->start);
            return CT_ERROR;
        }
        if (x->kind == 'p' && ct->state >= CT_STEPPING) {
            ct_logf(ct, CT_ERROR, "%s: %s is a parameter; set it before fmi2ExitInitializationMode "
                    "(after it, only inputs can be set)", call, x->name);
            return CT_ERROR;
        }
        x->value = values[k];
        x->set = 1;
        if (x->kind == 'i' && ct->state >= CT_STEPPING) {
            int st = ct_inner_set(&ct->inner[x->inst], x, call);
            if (st > CT_WARNING) {
                ct_logf(ct, st, "%s", ct->last_error);
                return st;
            }
        }
    }
    return CT_OK;
}

int ct_get(ct_container *ct, const char *call, const unsigned vr[], size_t n, char kind, double values[])
{
    size_t k;
    for (k = 0; k < n; k++) {
        ct_var *x = var_of(ct, vr[k]);
        if (vr[k] == 0 && kind == 'r') {   /* FMI 3.0: the independent variable */
            values[k] = ct->host_time;
            continue;
        }
        if (!x || !kind_ok(x, kind)) {
            ct_logf(ct, CT_ERROR, "%s: value reference %u is not a %s variable of this container", call, vr[k],
                    kind == 'r' ? "Real" : kind == 'i' ? "Integer" : "Boolean");
            return CT_ERROR;
        }
        values[k] = x->kind == 'o' ? ct->inner[x->inst].cur[x->col] : x->value;
    }
    return CT_OK;
}

int ct_enter_init(ct_container *ct, const char *call, double start)
{
    if (ct->state == CT_INIT) return CT_OK;   /* fmi2SetupExperiment, then fmi2EnterInitializationMode */
    if (ct->state != CT_INSTANTIATED) {
        ct_logf(ct, CT_ERROR, "%s: called after initialisation", call);
        return CT_ERROR;
    }
    if (!isnan(start) && start != (double)ct->start_tick / (double)ct->base)
        ct_logf(ct, CT_WARNING, "%s: start time %.17g is not the scenario's (%.17g): the container runs the "
                "scenario's schedule from its own start", call, start, (double)ct->start_tick / (double)ct->base);
    ct->state = CT_INIT;
    return CT_OK;
}

int ct_exit_init(ct_container *ct, const char *call)
{
    int i, st;
    if (ct->state != CT_INIT) {
        ct_logf(ct, CT_ERROR, "%s: not in initialization mode", call);
        return CT_ERROR;
    }
    for (i = 0; i < ct->n_inner; i++) {
        st = ct_inner_initialize(&ct->inner[i], ct->inner[i].t0);
        if (st > CT_WARNING) {
            ct_logf(ct, st, "%s: %s", call, ct->last_error);
            ct->state = CT_FAILED;
            return st;
        }
    }
    st = cte_start(ct);
    if (st > CT_WARNING) {
        ct->state = CT_FAILED;
        ct_logf(ct, st, "%s: %s", call, ct->last_error);
        return st;
    }
    ct->host_time = (double)ct->start_tick / (double)ct->base;
    ct->target_tick = ct->start_tick;
    ct->state = CT_STEPPING;
    st = cte_run_until(ct, ct->start_tick);   /* the points at the start (their rows are the outputs at it) */
    ct_take_rows(ct, ct->start_tick);
    if (st > CT_WARNING) {
        ct->state = st == CT_DISCARD && ct->ended ? CT_ENDED : CT_FAILED;
        ct_logf(ct, st, "%s: %s", call, ct->last_error);
    }
    return st;
}

void ct_take_rows(ct_container *ct, int64_t tick)
{
    int i;
    for (i = 0; i < ct->n_inner; i++) {
        ct_inner *in = &ct->inner[i];
        int k = 0;
        while (k < in->n_pend && in->pend_tick[k] <= tick) k++;
        if (k > 0) {
            memcpy(in->cur, in->pend + (size_t)(k - 1) * (size_t)in->n_rec, (size_t)in->n_rec * sizeof(double));
            memmove(in->pend, in->pend + (size_t)k * (size_t)in->n_rec,
                    (size_t)(in->n_pend - k) * (size_t)in->n_rec * sizeof(double));
            memmove(in->pend_tick, in->pend_tick + k, (size_t)(in->n_pend - k) * sizeof(int64_t));
            in->n_pend -= k;
        }
    }
}

void ct_row(ct_container *ct, int inst, int64_t tick, const double *values)
{
    ct_inner *in = &ct->inner[inst];
    if (tick <= ct->target_tick) {
        memcpy(in->cur, values, (size_t)in->n_rec * sizeof(double));
        return;
    }
    if (in->n_pend == CT_NPEND) {   /* never with the orchestrator's plans: keep the latest */
        memmove(in->pend, in->pend + in->n_rec, (size_t)(CT_NPEND - 1) * (size_t)in->n_rec * sizeof(double));
        memmove(in->pend_tick, in->pend_tick + 1, (CT_NPEND - 1) * sizeof(int64_t));
        in->n_pend--;
    }
    memcpy(in->pend + (size_t)in->n_pend * (size_t)in->n_rec, values, (size_t)in->n_rec * sizeof(double));
    in->pend_tick[in->n_pend++] = tick;
}

int ct_do_step(ct_container *ct, const char *call, double t, double h, int *terminated)
{
    double x, tol;
    int64_t target;
    int st;
    *terminated = ct->state == CT_ENDED;
    if (ct->state != CT_STEPPING) {
        ct_logf(ct, CT_ERROR, "%s: %s", call, ct->state == CT_ENDED ? "the simulation has ended (see the "
                "message before)" : ct->state == CT_FAILED ? "an earlier call failed" : "not initialised");
        return CT_ERROR;
    }
    if (!(h > 0.0) || !isfinite(h)) {
        ct_logf(ct, CT_ERROR, "%s: communicationStepSize %.17g: the step must be > 0", call, h);
        return CT_ERROR;
    }
    tol = 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0);
    if (!(fabs(t - ct->host_time) <= tol)) {
        ct_logf(ct, CT_ERROR, "%s: currentCommunicationPoint %.17g does not continue from %.17g (the end of the "
                "previous step): the container cannot jump in time", call, t, ct->host_time);
        return CT_ERROR;
    }
    x = (t + h) * (double)ct->base;
    target = (int64_t)floor(x + 1e-9 * (fabs(x) > 1.0 ? fabs(x) : 1.0));
    if (target > ct->target_tick) {
        ct_take_rows(ct, target);
        ct->target_tick = target;
        st = cte_run_until(ct, target);
        if (st > CT_WARNING) {
            ct->state = (st == CT_DISCARD && ct->ended) ? CT_ENDED : CT_FAILED;
            *terminated = ct->state == CT_ENDED;
            ct_logf(ct, st, "%s: %s", call, ct->last_error);
            return st;
        }
    }
    ct->host_time = t + h;
    return CT_OK;
}

int ct_terminate(ct_container *ct, const char *call)
{
    (void)call;
    ct->state = CT_TERMINATED;
    return CT_OK;
}

int ct_reset(ct_container *ct, const char *call)
{
    ct_logf(ct, CT_ERROR, "%s: reset is not supported; free the instance and instantiate a new one", call);
    return CT_ERROR;
}

double ct_last_time(const ct_container *ct)
{
    return ct->host_time;
}

int ct_terminated(const ct_container *ct)
{
    return ct->state == CT_ENDED;
}

/* ------------------------------------------------------------------ FMU states */

typedef struct {
    unsigned char *blob;   /* the container's variables, rows and time, then the executor's state */
    size_t n;
    void **inner;          /* each inner FMU's own state */
} ct_state;

static size_t core_size(const ct_container *ct)
{
    size_t n = 4 * sizeof(int64_t) + 2 * sizeof(double) * (size_t)ct->n_vars;
    int i;
    for (i = 0; i < ct->n_inner; i++)
        n += (1 + CT_NPEND) * sizeof(int64_t) + (1 + CT_NPEND) * (size_t)ct->inner[i].n_rec * sizeof(double);
    return n;
}

static void core_io(ct_container *ct, unsigned char *b, int save)
{
    size_t at = 0;
    int i, k;
    int64_t v[3] = {ct->state, ct->ended, ct->target_tick};
#define IO(ptr, len) do { if (save) memcpy(b + at, (ptr), (len)); else memcpy((ptr), b + at, (len)); \
                          at += (len); } while (0)
    IO(v, sizeof v);
    IO(&ct->host_time, sizeof(double));
    if (!save) {
        ct->state = (int)v[0];
        ct->ended = (int)v[1];
        ct->target_tick = v[2];
    }
    for (i = 0; i < ct->n_inner; i++) {
        ct_inner *in = &ct->inner[i];
        int64_t np = in->n_pend;
        IO(&np, sizeof np);
        in->n_pend = (int)np;
        IO(in->pend_tick, CT_NPEND * sizeof(int64_t));
        IO(in->cur, (size_t)in->n_rec * sizeof(double));
        IO(in->pend, CT_NPEND * (size_t)in->n_rec * sizeof(double));
    }
    for (k = 0; k < ct->n_vars; k++) {
        double set = ct->vars[k].set;
        IO(&ct->vars[k].value, sizeof(double));
        IO(&set, sizeof set);
        ct->vars[k].set = set != 0.0;
    }
#undef IO
}

static int between_steps(ct_container *ct, const char *call)
{
    if (ct->state == CT_STEPPING || ct->state == CT_ENDED) return 1;
    ct_logf(ct, CT_ERROR, "%s: the container's state can be saved and restored between host steps after "
            "initialisation only", call);
    return 0;
}

void ct_free_state(ct_container *ct, void **state)
{
    ct_state *s = (ct_state *)*state;
    int i;
    if (!s) return;
    for (i = 0; s->inner && i < ct->n_inner; i++) ct_inner_free_state(&ct->inner[i], &s->inner[i]);
    free(s->inner);
    free(s->blob);
    free(s);
    *state = NULL;
}

static ct_state *new_state(ct_container *ct)
{
    ct_state *s = (ct_state *)calloc(1, sizeof(ct_state));
    if (s) s->inner = (void **)calloc((size_t)ct->n_inner + 1, sizeof(void *));
    if (s && !s->inner) {
        free(s);
        s = NULL;
    }
    return s;
}

int ct_get_state(ct_container *ct, const char *call, void **state)
{
    ct_state *s;
    size_t core;
    int i, st;
    if (!between_steps(ct, call)) return CT_ERROR;
    if (*state) ct_free_state(ct, state);
    if (!(s = new_state(ct))) return CT_FATAL;
    for (i = 0; i < ct->n_inner; i++)
        if ((st = ct_inner_get_state(&ct->inner[i], &s->inner[i])) > CT_WARNING) {
            ct_logf(ct, st, "%s: %s", call, ct->last_error);
            *state = s;
            ct_free_state(ct, state);
            return st;
        }
    core = core_size(ct);
    s->n = core + cte_state_size(ct);
    s->blob = (unsigned char *)malloc(s->n);
    if (!s->blob || cte_state_save(ct, s->blob + core, s->n - core)) {
        ct_logf(ct, CT_ERROR, "%s: the executor's state could not be saved", call);
        *state = s;
        ct_free_state(ct, state);
        return CT_ERROR;
    }
    core_io(ct, s->blob, 1);
    *state = s;
    return CT_OK;
}

int ct_set_state(ct_container *ct, const char *call, void *state)
{
    ct_state *s = (ct_state *)state;
    size_t core = core_size(ct);
    int i, st;
    if (!s || s->n < core) {
        ct_logf(ct, CT_ERROR, "%s: not a state of this container", call);
        return CT_ERROR;
    }
    if (!between_steps(ct, call)) return CT_ERROR;
    for (i = 0; i < ct->n_inner; i++)
        if ((st = ct_inner_set_state(&ct->inner[i], s->inner[i])) > CT_WARNING) {
            ct_logf(ct, st, "%s: %s", call, ct->last_error);
            ct->state = CT_FAILED;
            return st;
        }
    if (cte_state_load(ct, s->blob + core, s->n - core)) {
        ct_logf(ct, CT_ERROR, "%s: the executor's state does not fit this container", call);
        ct->state = CT_FAILED;
        return CT_ERROR;
    }
    core_io(ct, s->blob, 0);
    return CT_OK;
}

/* serialised: "ctst" n_inner, (size, bytes) per inner FMU, then (size, bytes) of the blob */
int ct_serialized_size(ct_container *ct, const char *call, void *state, size_t *n)
{
    ct_state *s = (ct_state *)state;
    size_t total = 2 * sizeof(int64_t) + sizeof(int64_t) + (s ? s->n : 0), k;
    int i, st;
    if (!s) {
        ct_logf(ct, CT_ERROR, "%s: no state", call);
        return CT_ERROR;
    }
    for (i = 0; i < ct->n_inner; i++) {
        if ((st = ct_inner_state_size(&ct->inner[i], s->inner[i], &k)) > CT_WARNING) {
            ct_logf(ct, st, "%s: %s", call, ct->last_error);
            return st;
        }
        total += sizeof(int64_t) + k;
    }
    *n = total;
    return CT_OK;
}

int ct_serialize(ct_container *ct, const char *call, void *state, unsigned char *buf, size_t n)
{
    ct_state *s = (ct_state *)state;
    size_t need, at = 0, k;
    int64_t v;
    int i, st;
    if ((st = ct_serialized_size(ct, call, state, &need)) > CT_WARNING) return st;
    if (n < need) {
        ct_logf(ct, CT_ERROR, "%s: %lu bytes given, %lu needed", call, (unsigned long)n, (unsigned long)need);
        return CT_ERROR;
    }
    v = 0x63747374;   /* 'ctst' */
    memcpy(buf, &v, sizeof v), at += sizeof v;
    v = ct->n_inner;
    memcpy(buf + at, &v, sizeof v), at += sizeof v;
    for (i = 0; i < ct->n_inner; i++) {
        ct_inner_state_size(&ct->inner[i], s->inner[i], &k);
        v = (int64_t)k;
        memcpy(buf + at, &v, sizeof v), at += sizeof v;
        if ((st = ct_inner_serialize(&ct->inner[i], s->inner[i], buf + at, k)) > CT_WARNING) {
            ct_logf(ct, st, "%s: %s", call, ct->last_error);
            return st;
        }
        at += k;
    }
    v = (int64_t)s->n;
    memcpy(buf + at, &v, sizeof v), at += sizeof v;
    memcpy(buf + at, s->blob, s->n);
    return CT_OK;
}

int ct_deserialize(ct_container *ct, const char *call, const unsigned char *buf, size_t n, void **state)
{
    ct_state *s;
    size_t at = 2 * sizeof(int64_t);
    int64_t v[2];
    int i, st;
    if (n < at || (memcpy(v, buf, sizeof v), v[0] != 0x63747374 || v[1] != ct->n_inner)) {
        ct_logf(ct, CT_ERROR, "%s: not a serialised state of this container", call);
        return CT_ERROR;
    }
    if (!(s = new_state(ct))) return CT_FATAL;
    for (i = 0; i < ct->n_inner; i++) {
        int64_t k;
        if (at + sizeof k > n) break;
        memcpy(&k, buf + at, sizeof k), at += sizeof k;
        if (k < 0 || at + (size_t)k > n) break;
        if ((st = ct_inner_deserialize(&ct->inner[i], buf + at, (size_t)k, &s->inner[i])) > CT_WARNING) {
            ct_logf(ct, st, "%s: %s", call, ct->last_error);
            *state = s;
            ct_free_state(ct, state);
            return st;
        }
        at += (size_t)k;
    }
    if (i == ct->n_inner && at + sizeof(int64_t) <= n) {
        int64_t k;
        memcpy(&k, buf + at, sizeof k), at += sizeof k;
        if (k >= 0 && at + (size_t)k == n && (s->blob = (unsigned char *)malloc((size_t)k + 1))) {
            memcpy(s->blob, buf + at, (size_t)k);
            s->n = (size_t)k;
            if (*state) ct_free_state(ct, state);
            *state = s;
            return CT_OK;
        }
    }
    ct_logf(ct, CT_ERROR, "%s: a truncated or damaged serialised state", call);
    *state = s;
    ct_free_state(ct, state);
    return CT_ERROR;
}
