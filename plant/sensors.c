/* sensors.c -- C twin of plant/sensors.py (Sensor) and of its noise, plant/noise.py
 * (NormalStream: splitmix64 seeded with the seed, Box-Muller with libm's log, sqrt, cos, sin):
 * white Gaussian noise, bias, a latency of whole samples and fault windows (force, freeze,
 * dropout).  Same checks in the same order, the same noise stream bit for bit, the same
 * arithmetic; see the Python modules for the model and fmus/c/README.md for the contract.
 * Variables (MkVars): the table of fmus/sensor_fmu.py. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "mk_model.h"

#define N_CHANNELS 16
#define N_GROUPS 5
#define N_FAULT_WINDOWS 3
#define MAX_DELAY 1000                 /* plant.sensors.MAX_DELAY */
#define MAX_SEED 2147483647   /* 2^31 - 1: seeds are FMI Integers */
#define TIME_TOL 1e-9
#define TWO_PI (2.0 * 3.141592653589793)
#define GAMMA UINT64_C(0x9E3779B97F4A7C15)
enum { FAULT_FORCE = 0, FAULT_FREEZE = 1, FAULT_DROPOUT = 2 };

static const char *const CHANNELS[N_CHANNELS] = {
    "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
    "Omega1", "Omega2", "Omega3", "Omega4"};
static const char *const GROUPS[N_GROUPS] = {"position", "velocity", "attitude", "rates", "rotors"};
static const int GROUP_FIRST[N_GROUPS + 1] = {0, 3, 6, 9, 12, 16};

struct MkState {
    uint64_t x;                         /* the splitmix64 Weyl state: x_0 + k GAMMA after k outputs */
    int delay, head, n_measured;
    int measured[N_CHANNELS];           /* measured channels, ascending */
    double bias[N_CHANNELS], std[N_CHANNELS];
    int n_windows;
    struct { int ch, mode, active; double value, lo, hi, held; } w[N_FAULT_WINDOWS];
    int valid;            /* the Boolean output valid */
    double last[N_CHANNELS];
    double line[MAX_DELAY][N_CHANNELS]; /* the delay line */
};
const size_t mk_state_size = sizeof(struct MkState);

/* plant.noise.mix64 */
static uint64_t mix64(uint64_t z) {
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

/* NormalStream.row: 16 normals, Box-Muller pairs (plant.noise.box_muller) */
static void noise_row(struct MkState *s, double n[N_CHANNELS]) {
    for (int j = 0; j < N_CHANNELS; j += 2) {
        s->x += GAMMA;
        const uint64_t a = mix64(s->x);
        s->x += GAMMA;
        const uint64_t b = mix64(s->x);
        const double r = sqrt(-2.0 * log((double)((a >> 11) + 1) * 0x1p-53));
        const double ang = TWO_PI * ((double)(b >> 11) * 0x1p-53);
        n[j] = r * cos(ang);
        n[j + 1] = r * sin(ang);
    }
}

static void inputs(const MkVars *v, double y[N_CHANNELS]) {
    const double in[N_CHANNELS] = {v->x, v->y, v->z, v->vx, v->vy, v->vz, v->phi, v->theta, v->psi,
                                   v->p, v->q, v->r, v->Omega1, v->Omega2, v->Omega3, v->Omega4};
    for (int c = 0; c < N_CHANNELS; c++) y[c] = in[c];
}

static void publish(MkVars *v, const struct MkState *s, const double m[N_CHANNELS]) {
    double *out[N_CHANNELS] = {&v->x_m, &v->y_m, &v->z_m, &v->vx_m, &v->vy_m, &v->vz_m, &v->phi_m,
                               &v->theta_m, &v->psi_m, &v->p_m, &v->q_m, &v->r_m, &v->Omega1_m,
                               &v->Omega2_m, &v->Omega3_m, &v->Omega4_m};
    for (int c = 0; c < N_CHANNELS; c++) *out[c] = m[c];
    v->valid = s->valid;
}

/* Sensor.__init__ (the checks, in order) and Sensor.reset with the inputs as set */
int mk_setup(MkVars *v, struct MkState *s, double t0, MkError *err) {
    (void)t0;
    const int measure[N_GROUPS] = {v->measure_position, v->measure_velocity, v->measure_attitude,
                                      v->measure_rates, v->measure_rotors};
    const double noise[N_GROUPS] = {v->noise_position, v->noise_velocity, v->noise_attitude,
                                    v->noise_rates, v->noise_rotors};
    const double bias[N_GROUPS] = {v->bias_position, v->bias_velocity, v->bias_attitude,
                                   v->bias_rates, v->bias_rotors};
    const int channel[N_FAULT_WINDOWS] = {v->fault1_channel, v->fault2_channel, v->fault3_channel};
    const int mode[N_FAULT_WINDOWS] = {v->fault1_mode, v->fault2_mode, v->fault3_mode};
    const double value[N_FAULT_WINDOWS] = {v->fault1_value, v->fault2_value, v->fault3_value};
    const double start[N_FAULT_WINDOWS] = {v->fault1_start, v->fault2_start, v->fault3_start};
    const double end[N_FAULT_WINDOWS] = {v->fault1_end, v->fault2_end, v->fault3_end};
    char name[40];
    if (mk_check_integer(v->seed, "seed", 0, MAX_SEED, err)) return 1;
    if (mk_check_integer(v->delay_samples, "delay_samples", 0, MAX_DELAY, err)) return 1;
    s->delay = v->delay_samples;
    int on[N_CHANNELS] = {0};
    for (int g = 0; g < N_GROUPS; g++) {
        snprintf(name, sizeof name, "noise_%s", GROUPS[g]);
        if (mk_check_finite(noise[g], name, 1, err)) return 1;
        snprintf(name, sizeof name, "bias_%s", GROUPS[g]);
        if (mk_check_finite(bias[g], name, 0, err)) return 1;
        for (int c = GROUP_FIRST[g]; c < GROUP_FIRST[g + 1]; c++) {
            s->std[c] = noise[g], s->bias[c] = bias[g];
            on[c] = measure[g] != 0;   /* a Boolean (the framework stores 0 / 1) */
        }
    }
    s->n_measured = 0;
    for (int c = 0; c < N_CHANNELS; c++)
        if (on[c]) s->measured[s->n_measured++] = c;
    s->n_windows = 0;
    for (int i = 0; i < N_FAULT_WINDOWS; i++) {
        const int ch = channel[i], md = mode[i];
        snprintf(name, sizeof name, "fault%d_channel", i + 1);
        if (mk_check_integer(ch, name, -1, N_CHANNELS - 1, err)) return 1;
        if (ch < 0) continue;
        if (!on[ch])
            return mk_fail(err, "fault%d_channel = %d: channel %s is not measured by this sensor",
                           i + 1, ch, CHANNELS[ch]);
        snprintf(name, sizeof name, "fault%d_mode", i + 1);
        if (mk_check_integer(md, name, 0, 2, err)) return 1;
        snprintf(name, sizeof name, "fault%d_value", i + 1);
        if (mk_check_finite(value[i], name, 0, err)) return 1;
        snprintf(name, sizeof name, "fault%d_start", i + 1);
        if (mk_check_finite(start[i], name, 0, err)) return 1;
        snprintf(name, sizeof name, "fault%d_end", i + 1);
        if (mk_check_finite(end[i], name, 0, err)) return 1;
        if (end[i] < start[i])
            return mk_fail(err, "fault%d_end = %s: the window ends before its start fault%d_start = %s",
                           i + 1, MK_REPR(end[i]), i + 1, MK_REPR(start[i]));
        int n = s->n_windows++;
        s->w[n].ch = ch, s->w[n].mode = md, s->w[n].active = 0;
        s->w[n].value = value[i], s->w[n].lo = start[i] - TIME_TOL, s->w[n].hi = end[i] + TIME_TOL;
        s->w[n].held = 0.0;
    }
    s->x = mix64((uint64_t)v->seed + GAMMA);   /* NormalStream: x_0 = splitmix64(seed)[1] */
    /* reset(y): y + bias on the measured channels, no noise; fills the delay line */
    double y[N_CHANNELS], out[N_CHANNELS] = {0.0};
    inputs(v, y);
    for (int j = 0; j < s->n_measured; j++) {
        int c = s->measured[j];
        out[c] = y[c] + s->bias[c];
    }
    for (int c = 0; c < N_CHANNELS; c++) s->last[c] = out[c];
    for (int d = 0; d < s->delay; d++)
        for (int c = 0; c < N_CHANNELS; c++) s->line[d][c] = out[c];
    s->head = 0;
    s->valid = 1;
    publish(v, s, out);
    return 0;
}

/* Sensor.sample(t, inputs as set at t) */
int mk_step(MkVars *v, struct MkState *s, double t, double h, MkError *err) {
    (void)h;
    double y[N_CHANNELS], n[N_CHANNELS], m[N_CHANNELS] = {0.0};
    inputs(v, y);
    double tot = 0.0;   /* modelkit.schema.finite_inputs: the state is unchanged on error */
    for (int c = 0; c < N_CHANNELS; c++) tot += y[c];
    if (tot - tot != 0.0)
        for (int c = 0; c < N_CHANNELS; c++)
            if (!isfinite(y[c]))
                return mk_fail(err, "input %s = %s at t = %s s is not finite", CHANNELS[c],
                               MK_REPR(y[c]), MK_REPR(t));
    noise_row(s, n);
    for (int j = 0; j < s->n_measured; j++) {
        int c = s->measured[j];
        m[c] = y[c] + s->bias[c] + s->std[c] * n[c];
    }
    if (s->delay) {
        double *slot = s->line[s->head];
        for (int c = 0; c < N_CHANNELS; c++) {
            double tmp = slot[c];
            slot[c] = m[c];
            m[c] = tmp;
        }
        s->head = s->head + 1 < s->delay ? s->head + 1 : 0;
    }
    if (s->n_windows) {
        int valid = 1;
        for (int i = 0; i < s->n_windows; i++) {
            if (s->w[i].lo <= t && t <= s->w[i].hi) {
                int ch = s->w[i].ch;
                if (!s->w[i].active) {
                    s->w[i].active = 1;
                    s->w[i].held = s->last[ch];
                }
                if (s->w[i].mode == FAULT_FORCE) {
                    m[ch] = s->w[i].value;
                } else {
                    m[ch] = s->w[i].held;
                    if (s->w[i].mode == FAULT_DROPOUT) valid = 0;
                }
            } else {
                s->w[i].active = 0;
            }
        }
        s->valid = valid;
    }
    for (int c = 0; c < N_CHANNELS; c++) s->last[c] = m[c];
    publish(v, s, m);
    return 0;
}
