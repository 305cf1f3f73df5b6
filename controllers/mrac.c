/* mrac.c -- C twin of controllers/mrac.py: MRAC with integral feedback (24)-(35), inner loop of
 * Example 6 (feedback linearisation with the beliefs), outer loop of Example 2, bounded
 * adaptation by projection (adaptation.c).  Same checks in the same order, same operations in
 * the same order (see the Python module for the law and controllers/README.md for the
 * deviations); the Lyapunov solve (34) is mrac.lyapunov's Gaussian elimination. */
#include <math.h>

#include "adaptation.h"
#include "common.h"

#define N_CH 4
#define N_ST 10   /* per channel: x_ref (3), xi, Pi_x (3), Pi_Phi (3) */

struct MkState {
    int started, ref_rates, has_bounds;
    double Aref[N_CH][3];   /* row 2 of A_ref: -a_p, -a_d, -a_i */
    double PB[N_CH][3];     /* P B of (34) */
    double Kx[N_CH][3];     /* K_x = (-a_p, -a_d, -a_i) */
    QfInterval bounds[N_CH][6];
    double s[N_CH][N_ST], s0[N_CH][N_ST];
    QfReferenceJerk jerk;
};
const size_t mk_state_size = sizeof(struct MkState);

static const char *const CHANNELS[N_CH] = {"z", "phi", "theta", "psi"};

/* mrac.lyapunov for n = 3: P of A^T P + P A + Q = 0 by Gaussian elimination on the six unknowns
 * p11, p12, p13, p22, p23, p33 (partial pivoting: the first largest |pivot|) */
static int lyapunov3(const double A[3][3], const double Q[3][3], double P[3][3], MkError *err) {
    enum { n = 3, m = 6 };
    int idx[m][2], pos[n][n], k = 0;
    for (int i = 0; i < n; i++)
        for (int j = i; j < n; j++) idx[k][0] = i, idx[k][1] = j, pos[i][j] = pos[j][i] = k, k++;
    double M[m][m] = {{0.0}}, rhs[m] = {0.0}, x[m] = {0.0};
    for (int r = 0; r < m; r++) {
        const int i = idx[r][0], j = idx[r][1];
        for (k = 0; k < n; k++) {
            M[r][pos[k][j]] += A[k][i];   /* (A^T P)_ij = sum_k A_ki P_kj */
            M[r][pos[i][k]] += A[k][j];   /* (P A)_ij = sum_k P_ik A_kj */
        }
        rhs[r] = -Q[i][j];
    }
    for (int c = 0; c < m; c++) {
        int piv = c;
        for (int r = c + 1; r < m; r++)
            if (fabs(M[r][c]) > fabs(M[piv][c])) piv = r;
        if (M[piv][c] == 0.0)
            return mk_fail(err, "the Lyapunov equation (34) has no unique solution (A_ref not Hurwitz)");
        if (piv != c) {
            for (k = 0; k < m; k++) {
                const double tmp = M[c][k];
                M[c][k] = M[piv][k], M[piv][k] = tmp;
            }
            const double tmp = rhs[c];
            rhs[c] = rhs[piv], rhs[piv] = tmp;
        }
        for (int r = c + 1; r < m; r++) {
            const double f = M[r][c] / M[c][c];
            if (f != 0.0) {
                for (k = c; k < m; k++) M[r][k] -= f * M[c][k];
                rhs[r] -= f * rhs[c];
            }
        }
    }
    for (int c = m - 1; c >= 0; c--) {
        double acc = rhs[c];
        for (k = c + 1; k < m; k++) acc -= M[c][k] * x[k];
        x[c] = acc / M[c][c];
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) P[i][j] = x[pos[i][j]];
    return 0;
}

static void write_adapted(MkVars *v, const struct MkState *s) {
    double *pix[N_CH][3] = {{&v->Pix_z_p, &v->Pix_z_d, &v->Pix_z_i},
                            {&v->Pix_phi_p, &v->Pix_phi_d, &v->Pix_phi_i},
                            {&v->Pix_theta_p, &v->Pix_theta_d, &v->Pix_theta_i},
                            {&v->Pix_psi_p, &v->Pix_psi_d, &v->Pix_psi_i}};
    double *piphi[N_CH][3] = {{&v->PiPhi_z_1, &v->PiPhi_z_2, &v->PiPhi_z_3},
                              {&v->PiPhi_phi_1, &v->PiPhi_phi_2, &v->PiPhi_phi_3},
                              {&v->PiPhi_theta_1, &v->PiPhi_theta_2, &v->PiPhi_theta_3},
                              {&v->PiPhi_psi_1, &v->PiPhi_psi_2, &v->PiPhi_psi_3}};
    for (int c = 0; c < N_CH; c++)
        for (int k = 0; k < 3; k++) *pix[c][k] = s->s[c][4 + k], *piphi[c][k] = s->s[c][7 + k];
    v->mass_est = v->mass_hat * s->s[0][4] / s->Kx[0][0];
    v->Ixx_est = v->Ixx_hat * s->s[1][4] / s->Kx[1][0];
    v->Iyy_est = v->Iyy_hat * s->s[2][4] / s->Kx[2][0];
    v->Izz_est = v->Izz_hat * s->s[3][4] / s->Kx[3][0];
}

int mk_setup(MkVars *v, struct MkState *s, double t0, MkError *err) {
    if (qf_controller_check_base(v, err)) return 1;
    /* MRACController.validate */
    const QfNamedValue gammas[] = {{"Gamma_x_q", v->Gamma_x_q}, {"Gamma_x_qd", v->Gamma_x_qd},
                                   {"Gamma_x_xi", v->Gamma_x_xi}, {"Gamma_Phi_1", v->Gamma_Phi_1},
                                   {"Gamma_Phi_2", v->Gamma_Phi_2}, {"Gamma_Phi_3", v->Gamma_Phi_3}};
    for (int i = 0; i < 6; i++)
        if (!(gammas[i].value > 0.0))
            return mk_fail(err, "%s = %s: Gamma_x and Gamma_Phi of (33) must be positive definite (diagonal "
                           "entries > 0)", gammas[i].name, MK_REPR(gammas[i].value));
    if (!(v->Q_scale > 0.0))
        return mk_fail(err, "Q_scale = %s: Q of (34) must be positive definite", MK_REPR(v->Q_scale));
    if (v->sigma_mod < 0.0)
        return mk_fail(err, "sigma_mod = %s: leakage must be >= 0", MK_REPR(v->sigma_mod));
    if (qf_validate_outer(v->kp_xy, v->kd_xy, v->max_tilt, err)) return 1;
    if (qf_check_allocation(v->allocation, err)) return 1;
    /* design: per channel A_ref (31), the Hurwitz check, P of (34) */
    const double aref[N_CH][3] = {{v->Aref_z_p, v->Aref_z_d, v->Aref_z_i},
                                  {v->Aref_phi_p, v->Aref_phi_d, v->Aref_phi_i},
                                  {v->Aref_theta_p, v->Aref_theta_d, v->Aref_theta_i},
                                  {v->Aref_psi_p, v->Aref_psi_d, v->Aref_psi_i}};
    for (int c = 0; c < N_CH; c++) {
        const double ap = aref[c][0], ad = aref[c][1], ai = aref[c][2];
        if (!(ad > 0.0 && ai > 0.0 && ap * ad > ai))
            return mk_fail(err, "Aref_%s_p, Aref_%s_d, Aref_%s_i = (%s, %s, %s): A_ref of channel %s is not "
                           "Hurwitz; need a_d > 0, a_i > 0, a_p a_d > a_i", CHANNELS[c], CHANNELS[c],
                           CHANNELS[c], MK_REPR(ap), MK_REPR(ad), MK_REPR(ai), CHANNELS[c]);
        const double A[3][3] = {{0.0, 1.0, 0.0}, {-ap, -ad, -ai}, {1.0, 0.0, 0.0}};
        double Q[3][3], P[3][3];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) Q[i][j] = v->Q_scale * (i == j ? 1.0 : 0.0);
        if (lyapunov3(A, Q, P, err)) return 1;
        for (int k = 0; k < 3; k++) {
            s->Aref[c][k] = A[1][k];
            s->PB[c][k] = P[k][1];
            s->Kx[c][k] = -aref[c][k];
        }
    }
    const QfNamedValue factors[] = {{"mass_factor", v->mass_factor}, {"inertia_factor", v->inertia_factor}};
    const QfNamedValue bounds[] = {{"Pi_Phi_1_max_z", v->Pi_Phi_1_max_z},
                                   {"Pi_Phi_1_max_att", v->Pi_Phi_1_max_att}, {"Pi_Phi_max", v->Pi_Phi_max}};
    if (qf_check_bound_parameters(v->projection, factors, 2, v->proj_eps, bounds, 3, "init_nominal",
                                  v->init_nominal, err))
        return 1;
    s->has_bounds = v->projection != 0;
    if (s->has_bounds) {   /* projection_bounds */
        const double eps = v->proj_eps;
        for (int c = 0; c < N_CH; c++) {
            const double f = c == 0 ? v->mass_factor : v->inertia_factor;
            for (int k = 0; k < 3; k++)
                if (qf_interval(f * s->Kx[c][k], s->Kx[c][k] / f, eps, &s->bounds[c][k], err)) return 1;
            const double c1 = c == 0 ? v->Pi_Phi_1_max_z : v->Pi_Phi_1_max_att;
            if (qf_interval(-c1, c1, eps, &s->bounds[c][3], err)
                || qf_interval(-v->Pi_Phi_max, v->Pi_Phi_max, eps, &s->bounds[c][4], err)
                || qf_interval(-v->Pi_Phi_max, v->Pi_Phi_max, eps, &s->bounds[c][5], err))
                return 1;
        }
    }
    s->ref_rates = v->ref_rates != 0;
    /* reset */
    s->started = 0;
    s->jerk.has_t = 0;
    for (int c = 0; c < N_CH; c++)
        for (int k = 0; k < N_ST; k++) s->s[c][k] = s->s0[c][k] = 0.0;
    if (v->init_nominal)
        for (int c = 0; c < N_CH; c++)
            for (int k = 0; k < 3; k++) s->s[c][4 + k] = s->Kx[c][k];
    write_adapted(v, s);
    return 0;
}

static void regressor(int c, double zd, double phd, double thd, double psd, double om_bar, double ph[3]) {
    ph[0] = 1.0;
    if (c == 0) ph[1] = zd, ph[2] = zd * fabs(zd);
    else if (c == 1) ph[1] = thd * psd, ph[2] = om_bar * thd;
    else if (c == 2) ph[1] = phd * psd, ph[2] = om_bar * phd;
    else ph[1] = phd * thd, ph[2] = psd;
}

static double clip(double x, const QfInterval *b) { return x < b->lo ? b->lo : (x > b->hi ? b->hi : x); }

/* MRACController._rhs */
static void rhs(const struct MkState *st, int c, const double y[N_ST], double x0, double x1, const double ph[3],
                const MkVars *v, double d[N_ST]) {
    const double *r1 = st->Aref[c], *pb = st->PB[c];
    const double x2 = y[3];
    const double s = pb[0] * (x0 - y[0]) + pb[1] * (x1 - y[1]) + pb[2] * (x2 - y[2]);
    d[0] = y[1];
    d[1] = r1[0] * y[0] + r1[1] * y[1] + r1[2] * y[2];
    d[2] = y[0];
    d[3] = x0;
    d[4] = -v->Gamma_x_q * x0 * s;
    d[5] = -v->Gamma_x_qd * x1 * s;
    d[6] = -v->Gamma_x_xi * x2 * s;
    d[7] = v->Gamma_Phi_1 * ph[0] * s;
    d[8] = v->Gamma_Phi_2 * ph[1] * s;
    d[9] = v->Gamma_Phi_3 * ph[2] * s;
    const double lam = v->sigma_mod;
    if (lam != 0.0)
        for (int k = 4; k < N_ST; k++) d[k] -= lam * (y[k] - st->s0[c][k]);
    if (st->has_bounds)
        for (int k = 4; k < N_ST; k++) d[k] = qf_proj1(y[k], d[k], &st->bounds[c][k - 4]);
}

/* MRACController._rk4 (the general path: sigma_mod != 0) */
static void rk4(const struct MkState *st, int c, double y[N_ST], double x0, double x1, const double ph[3],
                double dt, const MkVars *v) {
    double k1[N_ST], k2[N_ST], k3[N_ST], k4[N_ST], tmp[N_ST];
    const double h2 = 0.5 * dt;
    rhs(st, c, y, x0, x1, ph, v, k1);
    for (int k = 0; k < N_ST; k++) tmp[k] = y[k] + h2 * k1[k];
    rhs(st, c, tmp, x0, x1, ph, v, k2);
    for (int k = 0; k < N_ST; k++) tmp[k] = y[k] + h2 * k2[k];
    rhs(st, c, tmp, x0, x1, ph, v, k3);
    for (int k = 0; k < N_ST; k++) tmp[k] = y[k] + dt * k3[k];
    rhs(st, c, tmp, x0, x1, ph, v, k4);
    const double h6 = dt / 6.0;
    for (int k = 0; k < N_ST; k++) y[k] = y[k] + h6 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]);
    if (st->has_bounds)
        for (int k = 4; k < N_ST; k++) y[k] = clip(y[k], &st->bounds[c][k - 4]);
}

int mk_step(MkVars *v, struct MkState *s, double t, double dt, MkError *err) {
    double meas[QF_N_MEAS], ref[QF_N_REF];
    if (qf_controller_inputs(v, t, meas, ref, err)) return 1;
    const double phi = meas[M_PHI], theta = meas[M_THETA];
    const double pr = meas[M_P], qr = meas[M_Q], rr = meas[M_R];
    const double sph = sin(phi), cph = cos(phi);
    const double sth = sin(theta), cth = cos(theta);
    const double tth = sth / cth;
    /* Euler rates (3) */
    const double phd = pr + sph * tth * qr + cph * tth * rr;
    const double thd = cph * qr - sph * rr;
    const double psd = (sph * qr + cph * rr) / cth;
    const double om_bar = meas[M_O1] - meas[M_O2] + meas[M_O3] - meas[M_O4];
    double phi_ref, theta_ref, dphr, dthr, jerk[3];
    if (s->ref_rates) qf_reference_jerk(&s->jerk, t, ref, jerk);
    qf_outer_loop(meas, ref, v->kp_xy, v->kd_xy, v->mass_hat, v->g, v->max_tilt, s->ref_rates ? jerk : NULL,
                  &phi_ref, &theta_ref, &dphr, &dthr);
    const double ex[N_CH] = {meas[M_Z] - ref[R_Z], phi - phi_ref, theta - theta_ref,
                             qf_wrap_angle(meas[M_PSI] - ref[R_PSI])};
    const double exd[N_CH] = {meas[M_VZ] - ref[R_VZ], phd - dphr, thd - dthr, psd - ref[R_PSI_DOT]};
    const double ff[N_CH] = {ref[R_AZ], 0.0, 0.0, ref[R_PSI_DDOT]};
    if (!s->started) {
        s->started = 1;
        for (int c = 0; c < N_CH; c++) {
            double *st = s->s[c];
            st[0] = ex[c], st[1] = exd[c], st[2] = 0.0, st[3] = 0.0;
            if (v->init_nominal) st[4] = s->Kx[c][0], st[5] = s->Kx[c][1], st[6] = s->Kx[c][2];
            for (int k = 0; k < N_ST; k++) s->s0[c][k] = st[k];
        }
    }
    double vc[N_CH];
    for (int c = 0; c < N_CH; c++) {
        double *st = s->s[c], ph[3];
        regressor(c, meas[M_VZ], phd, thd, psd, om_bar, ph);
        const double x0 = ex[c], x1 = exd[c], x2 = st[3];
        vc[c] = ff[c] + (st[4] * x0 + st[5] * x1 + st[6] * x2 - st[7] * ph[0] - st[8] * ph[1] - st[9] * ph[2]);
        rk4(s, c, st, x0, x1, ph, dt, v);
    }
    /* Example 6 feedback linearisation with the beliefs */
    const double u1 = v->mass_hat * (v->g - vc[0]) / (cph * cth);
    const double c2 = cth * cth;
    const double gd0 = (cph * phd * tth + sph * thd / c2) * qr + (-sph * phd * tth + cph * thd / c2) * rr;
    const double gd1 = -sph * phd * qr - cph * phd * rr;
    const double gd2 = ((cph * phd * cth + sph * sth * thd) * qr + (-sph * phd * cth + cph * sth * thd) * rr) / c2;
    const double a0 = vc[1] - gd0, a1 = vc[2] - gd1, a2 = vc[3] - gd2;
    const double w0 = a0 - sth * a2;
    const double w1 = cph * a1 + sph * cth * a2;
    const double w2 = -sph * a1 + cph * cth * a2;
    const double Ix = v->Ixx_hat, Iy = v->Iyy_hat, Iz = v->Izz_hat;
    const double h = v->I_P_hat * om_bar;
    const double u2 = Ix * w0 + (Iz - Iy) * qr * rr + qr * h;
    const double u3 = Iy * w1 + (Ix - Iz) * pr * rr - pr * h;
    const double u4 = Iz * w2 + (Iy - Ix) * pr * qr;
    if (qf_controller_outputs(v, u1, u2, u3, u4, phi_ref, theta_ref, v->allocation == 1, err)) return 1;
    write_adapted(v, s);
    return 0;
}
