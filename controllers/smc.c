/* smc.c -- C twin of controllers/smc.py: sliding mode control, (13)-(23), outer loop of
 * Example 3 through the geometry (S9)-(S10), inner loop of Example 4.  Same checks in the same
 * order, same operations in the same order (see the Python module for the law and
 * controllers/README.md for the choices).  The base (checks, mixer, clipping) is common.c. */
#include <math.h>

#include "common.h"

struct MkState {
    int sign;                   /* switching = 0: sw = sign, else sat */
    double inv_bw, inv_bwa;     /* 1 / boundary widths (1 for sign) */
    double ik[6];               /* 1 / (1 - k_i) of (21): x, y, u1..u4 */
    double c[4];                /* c_i = G_hat_i^-1 c: m c, Ixx c, Iyy c, Izz c */
    double d[3];                /* d_i of (22): d_rotor, l_hat d_rotor, c_T_hat d_rotor */
    int ref_rates;              /* p_ref, q_ref = phi_ref', theta_ref' (else 0) */
    QfReferenceJerk jerk;
};
const size_t mk_state_size = sizeof(struct MkState);

static double sign(double s) { return s > 0.0 ? 1.0 : (s < 0.0 ? -1.0 : 0.0); }
static double sat(double s) { return s > 1.0 ? 1.0 : (s < -1.0 ? -1.0 : s); }

int mk_setup(MkVars *v, struct MkState *s, double t0, MkError *err) {
    if (qf_controller_check_base(v, err)) return 1;
    /* SlidingModeController.validate */
    if (!(v->switching == 0 || v->switching == 1))   /* an Enumeration (smc.Switching) */
        return mk_fail(err, "switching = %d: must be 0 (sign) or 1 (boundary layer)", v->switching);
    if (v->boundary_width <= 0.0)
        return mk_fail(err, "boundary_width = %s: the boundary layer width must be > 0", MK_REPR(v->boundary_width));
    if (v->boundary_width_att <= 0.0)
        return mk_fail(err, "boundary_width_att = %s: the boundary layer width must be > 0",
                       MK_REPR(v->boundary_width_att));
    if (v->c <= 0.0) return mk_fail(err, "c = %s: (21) needs c > 0", MK_REPR(v->c));
    const struct { const char *name; double value; } K[] = {
        {"K_x", v->K_x}, {"K_y", v->K_y}, {"K_z", v->K_z},
        {"K_phi", v->K_phi}, {"K_theta", v->K_theta}, {"K_psi", v->K_psi}};
    for (int i = 0; i < 6; i++)
        if (K[i].value <= 0.0)
            return mk_fail(err, "%s = %s: the manifold slope must be > 0 (alpha(x1) = -K x1 must stabilise "
                           "(13), (15)-(16))", K[i].name, MK_REPR(K[i].value));
    const struct { const char *name; double value; } k[] = {
        {"k_ux", v->k_ux}, {"k_uy", v->k_uy}, {"k_u1", v->k_u1},
        {"k_u2", v->k_u2}, {"k_u3", v->k_u3}, {"k_u4", v->k_u4}};
    for (int i = 0; i < 6; i++)
        if (!(0.0 <= k[i].value && k[i].value < 1.0))
            return mk_fail(err, "%s = %s: (21)-(22) need k_i in [0, 1)", k[i].name, MK_REPR(k[i].value));
    const struct { const char *name; double value; } b[] = {
        {"rho_mass", v->rho_mass}, {"rho_inertia", v->rho_inertia}, {"d_rotor", v->d_rotor}};
    for (int i = 0; i < 3; i++)
        if (b[i].value < 0.0)
            return mk_fail(err, "%s = %s: an uncertainty bound must be >= 0", b[i].name, MK_REPR(b[i].value));
    if (!(0.0 < v->max_tilt && v->max_tilt < 0.5 * QF_PI))
        return mk_fail(err, "max_tilt = %s: must lie in (0, pi/2)", MK_REPR(v->max_tilt));
    if (!(0.0 < v->min_tilt_cos && v->min_tilt_cos <= 1.0))
        return mk_fail(err, "min_tilt_cos = %s: must lie in (0, 1]", MK_REPR(v->min_tilt_cos));
    if (qf_check_allocation(v->allocation, err)) return 1;

    /* SlidingModeController.reset: the constants of the per-step law */
    s->sign = v->switching == 0;
    s->inv_bw = s->sign ? 1.0 : 1.0 / v->boundary_width;
    s->inv_bwa = s->sign ? 1.0 : 1.0 / v->boundary_width_att;
    for (int i = 0; i < 6; i++) s->ik[i] = 1.0 / (1.0 - k[i].value);
    s->c[0] = v->mass_hat * v->c;
    s->c[1] = v->Ixx_hat * v->c;
    s->c[2] = v->Iyy_hat * v->c;
    s->c[3] = v->Izz_hat * v->c;
    s->d[0] = v->d_rotor;
    s->d[1] = v->arm_length_hat * v->d_rotor;
    s->d[2] = v->c_T_hat * v->d_rotor;
    s->ref_rates = v->ref_rates != 0;   /* a Boolean */
    s->jerk.has_t = 0;
    return 0;
}

int mk_step(MkVars *v, struct MkState *s, double t, double h, MkError *err) {
    double meas[QF_N_MEAS], ref[QF_N_REF];
    if (qf_controller_inputs(v, t, meas, ref, err)) return 1;
    double (*sw)(double) = s->sign ? sign : sat;
    const double rm = v->rho_mass, ri = v->rho_inertia;
    const double cm = s->c[0], cx = s->c[1], cy = s->c[2], cz = s->c[3];
    const double d1 = s->d[0], d23 = s->d[1], d4 = s->d[2];
    const double Kx = v->K_x, Ky = v->K_y, Kz = v->K_z, Kph = v->K_phi, Kth = v->K_theta, Kps = v->K_psi;
    const double ikx = s->ik[0], iky = s->ik[1], ik1 = s->ik[2], ik2 = s->ik[3], ik3 = s->ik[4],
                 ik4 = s->ik[5];
    const double m = v->mass_hat, g = v->g;
    const double Ixx = v->Ixx_hat, Iyy = v->Iyy_hat, Izz = v->Izz_hat;
    const double ibw = s->inv_bw, iba = s->inv_bwa;
    const double x = meas[M_X], y = meas[M_Y], z = meas[M_Z], vx = meas[M_VX], vy = meas[M_VY],
                 vz = meas[M_VZ], ph = meas[M_PHI], th = meas[M_THETA], ps = meas[M_PSI],
                 wp = meas[M_P], wq = meas[M_Q], wr = meas[M_R];
    const double O1 = meas[M_O1], O2 = meas[M_O2], O3 = meas[M_O3], O4 = meas[M_O4];
    const double xr = ref[R_X], yr = ref[R_Y], zr = ref[R_Z], psr = ref[R_PSI], vxr = ref[R_VX],
                 vyr = ref[R_VY], vzr = ref[R_VZ], psdr = ref[R_PSI_DOT], axr = ref[R_AX],
                 ayr = ref[R_AY], azr = ref[R_AZ], psddr = ref[R_PSI_DDOT];

    /* outer loop, Example 3 */
    const double evx = vx - vxr, evy = vy - vyr;
    const double sx = evx + Kx * (x - xr);
    const double sy = evy + Ky * (y - yr);
    const double anx = axr - Kx * evx;
    const double any_ = ayr - Ky * evy;
    const double bx = cm + rm * m * fabs(anx) * ikx;
    const double by = cm + rm * m * fabs(any_) * iky;
    const double fx = m * anx - bx * sw(sx * ibw);
    const double fy = m * any_ - by * sw(sy * ibw);
    double phr, thr;
    qf_attitude_from_acceleration(fx / m, fy / m, azr, psr, m, g, v->max_tilt, &phr, &thr);
    double dphr, dthr;
    if (s->ref_rates) {
        /* phi_ref', theta_ref': derivative of F / m_hat (beta held; the boundary layer's slope
         * inside the layer, 0 for sign), chain rule through (S9)-(S10) */
        double j[3], ahx, ahy;
        qf_reference_jerk(&s->jerk, t, ref, j);
        qf_horizontal_acceleration_estimate(ph, th, ps, azr, g, &ahx, &ahy);
        const double dsx = ahx - axr + Kx * evx, dsy = ahy - ayr + Ky * evy;
        double dax = j[0] - Kx * (ahx - axr);
        double day = j[1] - Ky * (ahy - ayr);
        if (!s->sign) {
            if (fabs(sx * ibw) < 1.0) dax -= bx / m * ibw * dsx;
            if (fabs(sy * ibw) < 1.0) day -= by / m * ibw * dsy;
        }
        qf_attitude_rates_from_acceleration(fx / m, fy / m, azr, psr, dax, day, j[2], psdr, g, v->max_tilt,
                                            &dphr, &dthr);
    } else {
        dphr = dthr = 0.0;
    }

    /* inner loop, Example 4: altitude */
    double cc = cos(ph) * cos(th);
    if (cc < v->min_tilt_cos) cc = v->min_tilt_cos;
    const double evz = vz - vzr;
    const double sz = evz + Kz * (z - zr);
    const double anz = g - azr + Kz * evz;
    const double b1 = cm + (rm * m * fabs(anz) + d1) * ik1;
    const double u1 = (m * anz + b1 * sw(sz * ibw)) / cc;

    /* attitude */
    const double hP = v->I_P_hat * (O1 - O2 + O3 - O4);
    const double er = wr - psdr;
    const double ep = wp - dphr, eq = wq - dthr;   /* e_omega: p_ref, q_ref = phi_ref', theta_ref' */
    const double sph = ep + Kph * (ph - phr);
    const double sth = eq + Kth * (th - thr);
    const double sps = er + Kps * qf_wrap_angle(ps - psr);
    const double n2 = (Izz - Iyy) * wq * wr + wq * hP - Ixx * Kph * ep;
    const double n3 = (Ixx - Izz) * wp * wr - wp * hP - Iyy * Kth * eq;
    const double n4 = (Iyy - Ixx) * wp * wq + Izz * (psddr - Kps * er);
    const double b2 = cx + (ri * fabs(n2) + d23) * ik2;
    const double b3 = cy + (ri * fabs(n3) + d23) * ik3;
    const double b4 = cz + (ri * fabs(n4) + d4) * ik4;
    const double u2 = n2 - b2 * sw(sph * iba);
    const double u3 = n3 - b3 * sw(sth * iba);
    const double u4 = n4 - b4 * sw(sps * iba);
    return qf_controller_outputs(v, u1, u2, u3, u4, phr, thr, v->allocation == 1, err);
}
