/* asmc.c -- C twin of controllers/asmc.py: adaptive sliding mode control (36)-(43) on
 * (z, phi, theta, psi), regressor (37) with the measured Omega_bar_P, outer loop of Example 2,
 * bounded adaptation by projection (adaptation.c).  Same checks in the same order, same
 * operations in the same order (see the Python module and controllers/README.md). */
#include <math.h>

#include "adaptation.h"
#include "common.h"

#define N_Y 56          /* Pi_1 (16, row-major), Pi_2 (36, row-major), d (4) */
#define MAX_ACTIVE N_Y

/* (43): positions (row, column) of gamma_1..gamma_9 in Gamma_Theta (4 x 9) */
static const int GAMMA_THETA_PATTERN[9][2] = {{0, 0}, {1, 2}, {1, 3}, {1, 6}, {2, 1}, {2, 4}, {2, 7}, {3, 5}, {3, 8}};
static const char *const CHANNELS[4] = {"z", "phi", "theta", "psi"};

typedef struct { int k, i, kind, j; double g; } Active;   /* kind 0: Pi_1 (w_j), 1: Pi_2 (Phi_j), 2: d_i */

struct MkState {
    int ref_rates, has_bounds, n_active, weight;
    double K[4], lam, mg;
    Active active[MAX_ACTIVE];
    QfInterval bounds[N_Y];
    double y[N_Y], y0[N_Y];
    QfReferenceJerk jerk;
};
const size_t mk_state_size = sizeof(struct MkState);

static void write_adapted(MkVars *v, const struct MkState *s) {
    const double *y = s->y;
    v->Pi1_11 = y[0], v->Pi1_22 = y[5], v->Pi1_33 = y[10], v->Pi1_44 = y[15];
    v->mass_est = -y[0];
    v->d_z = y[52], v->d_phi = y[53], v->d_theta = y[54], v->d_psi = y[55];
}

int mk_setup(MkVars *v, struct MkState *s, double t0, MkError *err) {
    if (qf_controller_check_base(v, err)) return 1;
    /* ASMCController.validate */
    const double K[4] = {v->K_z, v->K_phi, v->K_theta, v->K_psi};
    for (int c = 0; c < 4; c++)
        if (!(K[c] > 0.0))
            return mk_fail(err, "K_%s = %s: K of (39) must be positive definite", CHANNELS[c], MK_REPR(K[c]));
    const double G[4][4] = {{v->Gamma_eta_11, v->Gamma_eta_12, v->Gamma_eta_13, v->Gamma_eta_14},
                            {v->Gamma_eta_21, v->Gamma_eta_22, v->Gamma_eta_23, v->Gamma_eta_24},
                            {v->Gamma_eta_31, v->Gamma_eta_32, v->Gamma_eta_33, v->Gamma_eta_34},
                            {v->Gamma_eta_41, v->Gamma_eta_42, v->Gamma_eta_43, v->Gamma_eta_44}};
    for (int i = 0; i < 4; i++)
        for (int j = i + 1; j < 4; j++)
            if (fabs(G[i][j] - G[j][i]) > 1e-12 * qf_pymax(1.0, fabs(G[i][j])))
                return mk_fail(err, "Gamma_eta_%d%d = %s: Gamma_eta must be symmetric (Gamma_eta_%d%d = %s)", i + 1,
                               j + 1, MK_REPR(G[i][j]), j + 1, i + 1, MK_REPR(G[j][i]));
    for (int i = 0; i < 4; i++)
        if (!(G[i][i] > 0.0))
            return mk_fail(err, "Gamma_eta_%d%d = %s: Gamma_eta of (41) must be positive definite (diagonal "
                           "entries > 0)", i + 1, i + 1, MK_REPR(G[i][i]));
    {   /* asmc.cholesky_pivot: positive definite iff every Cholesky pivot > 0 */
        double L[4][4] = {{0.0}};
        for (int j = 0; j < 4; j++) {
            double d = G[j][j];
            for (int k = 0; k < j; k++) d -= L[j][k] * L[j][k];
            if (!(d > 0.0))
                return mk_fail(err, "Gamma_eta_11..Gamma_eta_44: Gamma_eta is not positive definite (Cholesky "
                               "pivot %d = %s <= 0)", j + 1, MK_REPR(d));
            L[j][j] = sqrt(d);
            for (int i = j + 1; i < 4; i++) {
                double acc = G[i][j];
                for (int k = 0; k < j; k++) acc -= L[i][k] * L[j][k];
                L[i][j] = acc / L[j][j];
            }
        }
    }
    const double gam[9] = {v->gamma_1, v->gamma_2, v->gamma_3, v->gamma_4, v->gamma_5,
                           v->gamma_6, v->gamma_7, v->gamma_8, v->gamma_9};
    for (int k = 0; k < 9; k++)
        if (!(gam[k] > 0.0))
            return mk_fail(err, "gamma_%d = %s: (43) needs gamma_j > 0", k + 1, MK_REPR(gam[k]));
    const double g0[4] = {v->gamma_0_z, v->gamma_0_phi, v->gamma_0_theta, v->gamma_0_psi};
    for (int c = 0; c < 4; c++)
        if (g0[c] < 0.0) return mk_fail(err, "gamma_0_%s = %s: must be >= 0", CHANNELS[c], MK_REPR(g0[c]));
    if (v->sigma_mod < 0.0) return mk_fail(err, "sigma_mod = %s: leakage must be >= 0", MK_REPR(v->sigma_mod));
    if (qf_validate_outer(v->kp_xy, v->kd_xy, v->max_tilt, err)) return 1;
    if (qf_check_allocation(v->allocation, err)) return 1;
    const QfNamedValue factors[] = {{"mass_factor", v->mass_factor}, {"inertia_factor", v->inertia_factor}};
    const QfNamedValue bounds[] = {{"Pi_1_cross_max", v->Pi_1_cross_max}, {"Pi_2_max_z", v->Pi_2_max_z},
                                   {"Pi_2_max_att", v->Pi_2_max_att}, {"d_max_z", v->d_max_z},
                                   {"d_max_att", v->d_max_att}};
    if (qf_check_bound_parameters(v->projection, factors, 2, v->proj_eps, bounds, 5, "init_beliefs",
                                  v->init_beliefs, err))
        return 1;
    s->has_bounds = v->projection != 0;
    if (s->has_bounds) {   /* projection_bounds */
        const double eps = v->proj_eps, mf = v->mass_factor, jf = v->inertia_factor, m = v->mass_hat;
        const double I[3] = {v->Ixx_hat, v->Iyy_hat, v->Izz_hat};
        int n = 0;
        for (int i = 0; i < 4; i++)
            for (int j = 0; j < 4; j++) {
                double lo, hi;
                if (i != j) lo = -v->Pi_1_cross_max, hi = v->Pi_1_cross_max;
                else if (i == 0) lo = -mf * m, hi = -m / mf;
                else lo = I[i - 1] / jf, hi = jf * I[i - 1];
                if (qf_interval(lo, hi, eps, &s->bounds[n++], err)) return 1;
            }
        for (int i = 0; i < 4; i++) {
            const double bound = i == 0 ? v->Pi_2_max_z : v->Pi_2_max_att;
            for (int j = 0; j < 9; j++)
                if (qf_interval(-bound, bound, eps, &s->bounds[n++], err)) return 1;
        }
        for (int i = 0; i < 4; i++) {
            const double bound = i == 0 ? v->d_max_z : v->d_max_att;
            if (qf_interval(-bound, bound, eps, &s->bounds[n++], err)) return 1;
        }
    }
    for (int c = 0; c < 4; c++) s->K[c] = K[c];
    double GT[4][9] = {{0.0}};
    for (int k = 0; k < 9; k++) GT[GAMMA_THETA_PATTERN[k][0]][GAMMA_THETA_PATTERN[k][1]] = gam[k];
    int na = 0;
    for (int i = 0; i < 4; i++) {
        for (int j = 0; j < 4; j++)
            if (G[i][j] != 0.0) s->active[na++] = (Active){4 * i + j, i, 0, j, G[i][j]};
        for (int j = 0; j < 9; j++)
            if (GT[i][j] != 0.0) s->active[na++] = (Active){16 + 9 * i + j, i, 1, j, GT[i][j]};
        if (g0[i] != 0.0) s->active[na++] = (Active){52 + i, i, 2, i, g0[i]};
    }
    s->n_active = na;
    s->lam = v->sigma_mod;
    s->weight = v->weight_regressor != 0;
    s->mg = s->weight ? 0.0 : v->mass_hat * v->g;
    s->ref_rates = v->ref_rates != 0;
    /* reset */
    for (int k = 0; k < N_Y; k++) s->y[k] = 0.0;
    if (v->init_beliefs) s->y[0] = -v->mass_hat, s->y[5] = v->Ixx_hat, s->y[10] = v->Iyy_hat,
                                s->y[15] = v->Izz_hat;
    for (int k = 0; k < N_Y; k++) s->y0[k] = s->y[k];
    s->jerk.has_t = 0;
    write_adapted(v, s);
    return 0;
}

/* ASMCController.adapt: one RK4 step of (41)-(42) (and d) across dt with sigma, w, Phi, M held */
static void adapt(struct MkState *st, double dt, const double s[4], const double w[4], const double Phi[9],
                  const double M[4]) {
    double *y = st->y;
    const double *y0 = st->y0, lam = st->lam;
    if (st->has_bounds) {
        for (int n = 0; n < st->n_active; n++) {
            const Active *a = &st->active[n];
            const double r = -M[a->i] * a->g * s[a->i] * (a->kind == 0 ? w[a->j] : a->kind == 1 ? Phi[a->j] : 1.0);
            const double rates[4] = {r, r, r, r};
            y[a->k] = qf_rk4_proj(y[a->k], rates, a->kind != 2 ? lam : 0.0, y0[a->k], &st->bounds[a->k], dt);
        }
        return;
    }
    const double h2 = 0.5 * dt, h6 = dt / 6.0;
    for (int n = 0; n < st->n_active; n++) {
        const Active *a = &st->active[n];
        const int k = a->k;
        const double r = -M[a->i] * a->g * s[a->i] * (a->kind == 0 ? w[a->j] : a->kind == 1 ? Phi[a->j] : 1.0);
        if (lam != 0.0 && a->kind != 2) {
            const double yk = y[k], yr = y0[k];
            const double k1 = r - lam * (yk - yr);
            const double k2 = r - lam * (yk + h2 * k1 - yr);
            const double k3 = r - lam * (yk + h2 * k2 - yr);
            const double k4 = r - lam * (yk + dt * k3 - yr);
            y[k] = yk + h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        } else {
            y[k] += dt * r;
        }
    }
}

int mk_step(MkVars *v, struct MkState *st, double t, double dt, MkError *err) {
    double meas[QF_N_MEAS], ref[QF_N_REF];
    if (qf_controller_inputs(v, t, meas, ref, err)) return 1;
    const double phi = meas[M_PHI], theta = meas[M_THETA];
    const double pr = meas[M_P], qr = meas[M_Q], rr = meas[M_R];
    const double sph = sin(phi), cph = cos(phi);
    const double sth = sin(theta), cth = cos(theta);
    const double phd = pr + (sph * qr + cph * rr) * sth / cth;   /* (3) */
    const double thd = cph * qr - sph * rr;
    const double psd = (sph * qr + cph * rr) / cth;
    const double zd = meas[M_VZ];
    const double om_bar = meas[M_O1] - meas[M_O2] + meas[M_O3] - meas[M_O4];
    double phi_ref, theta_ref, dphr, dthr, jerk[3];
    if (st->ref_rates) qf_reference_jerk(&st->jerk, t, ref, jerk);
    qf_outer_loop(meas, ref, v->kp_xy, v->kd_xy, v->mass_hat, v->g, v->max_tilt, st->ref_rates ? jerk : NULL,
                  &phi_ref, &theta_ref, &dphr, &dthr);
    const double K1 = st->K[0], K2 = st->K[1], K3 = st->K[2], K4 = st->K[3];
    const double e1 = meas[M_Z] - ref[R_Z], e2 = phi - phi_ref, e3 = theta - theta_ref,
                 e4 = qf_wrap_angle(meas[M_PSI] - ref[R_PSI]);
    const double ed1 = zd - ref[R_VZ], ed2 = phd - dphr, ed3 = thd - dthr, ed4 = psd - ref[R_PSI_DOT];
    const double s[4] = {ed1 + K1 * e1, ed2 + K2 * e2, ed3 + K3 * e3, ed4 + K4 * e4};   /* (38)-(39) */
    double w1 = ref[R_AZ] - K1 * ed1 - K1 * s[0];   /* weight_regressor: minus g */
    if (st->weight) w1 -= v->g;
    const double w[4] = {w1, -K2 * ed2 - K2 * s[1], -K3 * ed3 - K3 * s[2], ref[R_PSI_DDOT] - K4 * ed4 - K4 * s[3]};
    const double Phi[9] = {zd, om_bar * phd, om_bar * thd, thd * psd, phd * psd, phd * thd,
                           phd * phd, thd * thd, psd * psd};   /* (37) */
    const double *y = st->y;
    double a[4];
    for (int i = 0; i < 4; i++) {   /* (40) */
        const int b = 4 * i, c = 16 + 9 * i;
        a[i] = (y[b] * w[0] + y[b + 1] * w[1] + y[b + 2] * w[2] + y[b + 3] * w[3]
                + y[c] * Phi[0] + y[c + 1] * Phi[1] + y[c + 2] * Phi[2] + y[c + 3] * Phi[3]
                + y[c + 4] * Phi[4] + y[c + 5] * Phi[5] + y[c + 6] * Phi[6] + y[c + 7] * Phi[7]
                + y[c + 8] * Phi[8] + y[52 + i]);
    }
    const double cc = cph * cth;
    const double M[4] = {cc > 0.0 ? -1.0 : 1.0, 1.0, cph > 0.0 ? 1.0 : -1.0, cph / cth > 0.0 ? 1.0 : -1.0};
    adapt(st, dt, s, w, Phi, M);
    const double u1 = (st->mg + a[0]) / cc;
    if (qf_controller_outputs(v, u1, a[1], a[2], a[3], phi_ref, theta_ref, v->allocation == 1, err)) return 1;
    write_adapted(v, st);
    return 0;
}
