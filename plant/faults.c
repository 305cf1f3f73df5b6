/* faults.c -- C twin of plant/faults.py (RotorFaults): the schedule of the
 * propeller efficiencies eta_1..eta_4 in (7).  Same checks in the same order,
 * same arithmetic; see plant/faults.py for the model and fmus/c/README.md for
 * the contract.  Variables (MkVars): the table of fmus/faults_fmu.py. */
#include <math.h>
#include <stdio.h>

#include "mk_model.h"

#define N_FAULTS 3
#define TIME_TOL 1e-9

struct MkState {
    int n;
    struct { int rotor; double lo, eff, ramp, start; } f[N_FAULTS];   /* rotor 0..3 */
};
const size_t mk_state_size = sizeof(struct MkState);

static void efficiencies(const struct MkState *s, double t, double eta[4]) {
    eta[0] = eta[1] = eta[2] = eta[3] = 1.0;
    for (int k = 0; k < s->n; k++) {
        double f;
        if (t >= s->f[k].lo) {
            if (s->f[k].ramp > 0.0 && t < s->f[k].start + s->f[k].ramp) {
                double d = t - s->f[k].start;
                if (0.0 > d) d = 0.0;   /* Python's max(d, 0.0): keeps d unless 0.0 > d */
                f = 1.0 + (s->f[k].eff - 1.0) * d / s->f[k].ramp;
            } else {
                f = s->f[k].eff;
            }
            eta[s->f[k].rotor] *= f;
        }
    }
}

static void publish(MkVars *v, const struct MkState *s, double t) {
    double eta[4];
    efficiencies(s, t, eta);
    v->eta1 = eta[0], v->eta2 = eta[1], v->eta3 = eta[2], v->eta4 = eta[3];
}

int mk_setup(MkVars *v, struct MkState *s, double t0, MkError *err) {
    const int rotor[N_FAULTS] = {v->fault1_rotor, v->fault2_rotor, v->fault3_rotor};
    const double start[N_FAULTS] = {v->fault1_start, v->fault2_start, v->fault3_start};
    const double eff[N_FAULTS] = {v->fault1_efficiency, v->fault2_efficiency, v->fault3_efficiency};
    const double ramp[N_FAULTS] = {v->fault1_ramp, v->fault2_ramp, v->fault3_ramp};
    char name[32];
    s->n = 0;
    for (int i = 0; i < N_FAULTS; i++) {
        const int r = rotor[i];   /* Rotor: 0 = none */
        snprintf(name, sizeof name, "fault%d_rotor", i + 1);
        if (mk_check_integer(r, name, 0, 4, err)) return 1;
        snprintf(name, sizeof name, "fault%d_start", i + 1);
        if (mk_check_finite(start[i], name, 0, err)) return 1;
        snprintf(name, sizeof name, "fault%d_ramp", i + 1);
        if (mk_check_finite(ramp[i], name, 1, err)) return 1;
        if (!(0.0 <= eff[i] && eff[i] <= 1.0))
            return mk_fail(err, "fault%d_efficiency = %s: must be in [0, 1]", i + 1, MK_REPR(eff[i]));
        if (r) {
            s->f[s->n].rotor = r - 1;
            s->f[s->n].lo = start[i] - TIME_TOL;
            s->f[s->n].eff = eff[i];
            s->f[s->n].ramp = ramp[i];
            s->f[s->n].start = start[i];
            s->n++;
        }
    }
    publish(v, s, t0);
    return 0;
}

MK_TIME_SIGNAL_STEP(publish)   /* outputs at t, held over [t, t + h) */
