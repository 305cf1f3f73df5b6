/* common.c -- C twin of controllers/common.py and controllers/outer_example2.py (see common.h).
 * The mixer functions are the twins of plant/mixer.py's thrusts_from_wrench and
 * wrench_from_thrusts, which controllers/common.py imports. */
#include <math.h>

#include "common.h"

double qf_pymod(double a, double b) {
    double mod = fmod(a, b);
    if (mod != 0.0) {
        if ((b < 0.0) != (mod < 0.0)) mod += b;
    } else {
        mod = copysign(0.0, b);
    }
    return mod;
}

#define QF_TWO_PI (2.0 * QF_PI)

double qf_wrap_angle(double a) { return qf_pymod(a + QF_PI, QF_TWO_PI) - QF_PI; }

int qf_controller_check_base(const MkVars *v, MkError *err) {
    /* every parameter finite, in table order (the beliefs, then the gains) */
#define QF_CHECK_FINITE(name, type, causality, start)                                              \
    if ((causality) == MK_PARAMETER && (type) == MK_REAL && !isfinite((double)v->name))            \
        return mk_fail(err, "%s = %s: must be finite", #name, MK_REPR((double)v->name));
    MK_VARIABLES(QF_CHECK_FINITE)
#undef QF_CHECK_FINITE
    const struct { const char *name; double value; } positive[] = {
        {"mass_hat", v->mass_hat}, {"Ixx_hat", v->Ixx_hat}, {"Iyy_hat", v->Iyy_hat},
        {"Izz_hat", v->Izz_hat}, {"arm_length_hat", v->arm_length_hat},
        {"k_thrust_hat", v->k_thrust_hat}, {"T_max_hat", v->T_max_hat}, {"g", v->g}};
    for (size_t i = 0; i < sizeof positive / sizeof positive[0]; i++)
        if (positive[i].value <= 0.0)
            return mk_fail(err, "%s = %s: must be > 0", positive[i].name, MK_REPR(positive[i].value));
    if (v->c_T_hat <= 0.0)
        return mk_fail(err, "c_T_hat = %s: must be > 0 (mixer (6) invertible iff l c_T != 0)",
                       MK_REPR(v->c_T_hat));
    return 0;
}

int qf_controller_inputs(const MkVars *v, double t, double meas[QF_N_MEAS], double ref[QF_N_REF],
                         MkError *err) {
    static const char *const meas_names[QF_N_MEAS] = {
        "x_m", "y_m", "z_m", "vx_m", "vy_m", "vz_m", "phi_m", "theta_m", "psi_m", "p_m", "q_m", "r_m",
        "Omega1_m", "Omega2_m", "Omega3_m", "Omega4_m"};
    static const char *const ref_names[QF_N_REF] = {
        "x_ref", "y_ref", "z_ref", "psi_ref", "vx_ref", "vy_ref", "vz_ref", "psi_dot_ref",
        "ax_ref", "ay_ref", "az_ref", "psi_ddot_ref"};
    const double m[QF_N_MEAS] = {v->x_m, v->y_m, v->z_m, v->vx_m, v->vy_m, v->vz_m, v->phi_m,
                                 v->theta_m, v->psi_m, v->p_m, v->q_m, v->r_m, v->Omega1_m,
                                 v->Omega2_m, v->Omega3_m, v->Omega4_m};
    const double r[QF_N_REF] = {v->x_ref, v->y_ref, v->z_ref, v->psi_ref, v->vx_ref, v->vy_ref,
                                v->vz_ref, v->psi_dot_ref, v->ax_ref, v->ay_ref, v->az_ref,
                                v->psi_ddot_ref};
    for (int i = 0; i < QF_N_MEAS; i++) {
        if (!isfinite(m[i]))
            return mk_fail(err, "input %s = %s at t = %s s is not finite", meas_names[i], MK_REPR(m[i]),
                           MK_REPR(t));
        meas[i] = m[i];
    }
    for (int i = 0; i < QF_N_REF; i++) {
        if (!isfinite(r[i]))
            return mk_fail(err, "input %s = %s at t = %s s is not finite", ref_names[i], MK_REPR(r[i]),
                           MK_REPR(t));
        ref[i] = r[i];
    }
    return 0;
}

int qf_check_allocation(int allocation, MkError *err) {
    if (!(allocation == 0 || allocation == 1))
        return mk_fail(err, "allocation = %d: must be 0 (inverse of (6) clipped per rotor) or 1 "
                       "(prioritised: roll and pitch, then thrust, then yaw)", allocation);
    return 0;
}

int qf_controller_outputs(MkVars *v, double u1, double u2, double u3, double u4, double phi_ref,
                          double theta_ref, int prioritised, MkError *err) {
    const double l = v->arm_length_hat, cT = v->c_T_hat, T_max = v->T_max_hat;
    double T[4];
    if (prioritised) {
        /* common.allocate_prioritised: roll and pitch, then thrust, then yaw */
        double a = 0.25 * u1, b = u2 / (2.0 * l), c = u3 / (2.0 * l), d = u4 / (4.0 * cT);
        const double h = 0.5 * T_max, ab = fabs(b), ac = fabs(c);
        double m = ac > ab ? ac : ab;
        if (m > h) {
            const double k = h / m;
            b = b * k, c = c * k, m = h;
        }
        const double hi = T_max - m;
        a = a < m ? m : (a > hi ? hi : a);
        T[0] = a + c, T[1] = a - b, T[2] = a - c, T[3] = a + b;
        const double d_hi = qf_pymin(qf_pymin(qf_pymin(T_max - T[1], T_max - T[3]), T[0]), T[2]);
        const double d_lo = -qf_pymin(qf_pymin(qf_pymin(T[1], T[3]), T_max - T[0]), T_max - T[2]);
        d = d < d_lo ? d_lo : (d > d_hi ? d_hi : d);
        T[0] = T[0] - d, T[1] = T[1] + d, T[2] = T[2] - d, T[3] = T[3] + d;
    } else {
        /* plant.mixer.thrusts_from_wrench */
        if (l * cT == 0.0) return mk_fail(err, "mixer (6) is singular: arm_length * c_T must be nonzero");
        const double a = 0.25 * u1, b = u2 / (2.0 * l), c = u3 / (2.0 * l), d = u4 / (4.0 * cT);
        T[0] = a + c - d, T[1] = a - b + d, T[2] = a - c - d, T[3] = a + b + d;
    }
    /* common.allocate: min(max(T, 0), T_max) */
    for (int i = 0; i < 4; i++) {
        T[i] = 0.0 > T[i] ? 0.0 : T[i];
        T[i] = T_max < T[i] ? T_max : T[i];
    }
    v->T1 = T[0], v->T2 = T[1], v->T3 = T[2], v->T4 = T[3];
    /* plant.mixer.wrench_from_thrusts */
    v->u1 = T[0] + T[1] + T[2] + T[3];
    v->u2 = l * (T[3] - T[1]);
    v->u3 = l * (T[0] - T[2]);
    v->u4 = cT * (-T[0] + T[1] - T[2] + T[3]);
    v->phi_ref = phi_ref;
    v->theta_ref = theta_ref;
    return 0;
}

double qf_attitude_from_acceleration(double ax, double ay, double az, double psi_ref, double m_hat,
                                     double g, double max_tilt, double *phi_out, double *theta_out) {
    double fz = g - az;
    if (fz < 0.1 * g) fz = 0.1 * g;
    const double u1 = m_hat * sqrt(ax * ax + ay * ay + fz * fz);
    const double ux = -m_hat * ax / u1;
    const double uy = -m_hat * ay / u1;
    const double sps = sin(psi_ref), cps = cos(psi_ref);
    const double s_phi = ux * sps - uy * cps;
    double phi = asin(qf_pymin(qf_pymax(s_phi, -1.0), 1.0));
    const double s_th = (ux * cps + uy * sps) / cos(phi);
    double theta = asin(qf_pymin(qf_pymax(s_th, -1.0), 1.0));
    phi = qf_pymin(qf_pymax(phi, -max_tilt), max_tilt);
    theta = qf_pymin(qf_pymax(theta, -max_tilt), max_tilt);
    *phi_out = phi;
    *theta_out = theta;
    return u1;
}

void qf_attitude_rates_from_acceleration(double ax, double ay, double az, double psi_ref, double dax,
                                         double day, double daz, double psi_dot_ref, double g,
                                         double max_tilt, double *dphi_out, double *dth_out) {
    double fz = g - az, dfz = -daz;
    if (fz < 0.1 * g) fz = 0.1 * g, dfz = 0.0;
    const double n = sqrt(ax * ax + ay * ay + fz * fz);
    const double dn = (ax * dax + ay * day + fz * dfz) / n;
    const double ux = -ax / n, uy = -ay / n;
    const double dux = -(dax * n - ax * dn) / (n * n);
    const double duy = -(day * n - ay * dn) / (n * n);
    const double sps = sin(psi_ref), cps = cos(psi_ref);
    const double s_phi = qf_pymin(qf_pymax(ux * sps - uy * cps, -1.0), 1.0);
    const double ds_phi = dux * sps - duy * cps + (ux * cps + uy * sps) * psi_dot_ref;
    const double phi = asin(s_phi);
    const double cphi = cos(phi);
    double dphi = cphi > 1e-9 ? ds_phi / cphi : 0.0;
    const double q = ux * cps + uy * sps;
    const double dq = dux * cps + duy * sps + (-ux * sps + uy * cps) * psi_dot_ref;
    const double s_th = q / cphi;
    const double ds_th = (dq * cphi + q * sin(phi) * dphi) / (cphi * cphi);
    const double s_th_c = qf_pymin(qf_pymax(s_th, -1.0), 1.0);
    const double cth = sqrt(qf_pymax(1.0 - s_th_c * s_th_c, 0.0));
    double dth = cth > 1e-9 ? ds_th / cth : 0.0;
    if (fabs(phi) >= max_tilt) dphi = 0.0;
    if (fabs(asin(s_th_c)) >= max_tilt) dth = 0.0;
    *dphi_out = dphi;
    *dth_out = dth;
}

void qf_horizontal_acceleration_estimate(double phi, double theta, double psi, double az_ref, double g,
                                         double *ax, double *ay) {
    const double sph = sin(phi), cph = cos(phi);
    const double sth = sin(theta), cth = cos(theta);
    const double sps = sin(psi), cps = cos(psi);
    const double k = -(g - az_ref) / (cph * cth);
    *ax = k * (cph * sth * cps + sph * sps);
    *ay = k * (cph * sth * sps - sph * cps);
}

void qf_reference_jerk(QfReferenceJerk *rj, double t, const double ref[QF_N_REF], double j[3]) {
    const double a[3] = {ref[R_AX], ref[R_AY], ref[R_AZ]};
    if (!rj->has_t || !(t > rj->t)) {
        j[0] = j[1] = j[2] = 0.0;
    } else {
        const double h = 1.0 / (t - rj->t);
        for (int i = 0; i < 3; i++) j[i] = (a[i] - rj->a[i]) * h;
    }
    rj->has_t = 1;
    rj->t = t;
    for (int i = 0; i < 3; i++) rj->a[i] = a[i];
}

int qf_validate_outer(double kp_xy, double kd_xy, double max_tilt, MkError *err) {
    if (!(kp_xy > 0.0))
        return mk_fail(err, "kp_xy = %s: must be > 0 (PD outer loop of Example 2)", MK_REPR(kp_xy));
    if (!(kd_xy > 0.0))
        return mk_fail(err, "kd_xy = %s: must be > 0 (PD outer loop of Example 2)", MK_REPR(kd_xy));
    if (!(0.0 < max_tilt && max_tilt < 1.5707963267948966))
        return mk_fail(err, "max_tilt = %s: must lie in (0, pi/2)", MK_REPR(max_tilt));
    return 0;
}

void qf_outer_loop(const double meas[QF_N_MEAS], const double ref[QF_N_REF], double kp, double kd,
                   double m_hat, double g, double max_tilt, const double *jerk, double *phi_ref,
                   double *theta_ref, double *dphi_ref, double *dtheta_ref) {
    const double ax = ref[R_AX] + kp * (ref[R_X] - meas[M_X]) + kd * (ref[R_VX] - meas[M_VX]);
    const double ay = ref[R_AY] + kp * (ref[R_Y] - meas[M_Y]) + kd * (ref[R_VY] - meas[M_VY]);
    qf_attitude_from_acceleration(ax, ay, ref[R_AZ], ref[R_PSI], m_hat, g, max_tilt, phi_ref, theta_ref);
    if (jerk == NULL) {
        *dphi_ref = *dtheta_ref = 0.0;
        return;
    }
    double ahx, ahy;
    qf_horizontal_acceleration_estimate(meas[M_PHI], meas[M_THETA], meas[M_PSI], ref[R_AZ], g, &ahx, &ahy);
    const double dax = jerk[0] + kp * (ref[R_VX] - meas[M_VX]) + kd * (ref[R_AX] - ahx);
    const double day = jerk[1] + kp * (ref[R_VY] - meas[M_VY]) + kd * (ref[R_AY] - ahy);
    qf_attitude_rates_from_acceleration(ax, ay, ref[R_AZ], ref[R_PSI], dax, day, jerk[2], ref[R_PSI_DOT], g,
                                        max_tilt, dphi_ref, dtheta_ref);
}
