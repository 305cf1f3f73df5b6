/* pid.c -- C twin of controllers/pid.py: the cascaded PID baseline (position P -> velocity PID
 * -> attitude by (S9)-(S10) -> attitude P -> rate PID).  Same checks in the same order, same
 * operations in the same order (see the Python module).  The base is common.c. */
#include <math.h>

#include "common.h"

struct MkState {
    double iv[3], iw[3];   /* clamped integrators (acceleration units) */
    double dv[3], dw[3];   /* filtered derivatives of the measured velocity and body rates */
    double prev[6];        /* previous sample of (vx, vy, vz, p, q, r) */
    int has_prev;          /* Python: _prev is not None */
    double prev_dt;
};
const size_t mk_state_size = sizeof(struct MkState);

static double clamp(double x, double lim) { return x > lim ? lim : (x < -lim ? -lim : x); }

int mk_setup(MkVars *v, struct MkState *s, double t0, MkError *err) {
    if (qf_controller_check_base(v, err)) return 1;
    const struct { const char *name; double value; } kp[] = {
        {"Kp_xy", v->Kp_xy}, {"Kp_z", v->Kp_z}, {"Kp_vxy", v->Kp_vxy}, {"Kp_vz", v->Kp_vz},
        {"Kp_att", v->Kp_att}, {"Kp_yaw", v->Kp_yaw}, {"Kp_rate_rp", v->Kp_rate_rp},
        {"Kp_rate_yaw", v->Kp_rate_yaw}};
    for (size_t i = 0; i < sizeof kp / sizeof kp[0]; i++)
        if (kp[i].value <= 0.0)
            return mk_fail(err, "%s = %s: a proportional gain must be > 0", kp[i].name, MK_REPR(kp[i].value));
    const struct { const char *name; double value; } nn[] = {
        {"Ki_vxy", v->Ki_vxy}, {"Kd_vxy", v->Kd_vxy}, {"Ki_vz", v->Ki_vz}, {"Kd_vz", v->Kd_vz},
        {"Ki_rate_rp", v->Ki_rate_rp}, {"Kd_rate_rp", v->Kd_rate_rp}, {"Ki_rate_yaw", v->Ki_rate_yaw},
        {"Kd_rate_yaw", v->Kd_rate_yaw}, {"I_lim_vxy", v->I_lim_vxy}, {"I_lim_vz", v->I_lim_vz},
        {"I_lim_rate", v->I_lim_rate}};
    for (size_t i = 0; i < sizeof nn / sizeof nn[0]; i++)
        if (nn[i].value < 0.0) return mk_fail(err, "%s = %s: must be >= 0", nn[i].name, MK_REPR(nn[i].value));
    if (v->tau_d <= 0.0)
        return mk_fail(err, "tau_d = %s: the derivative filter time constant must be > 0", MK_REPR(v->tau_d));
    if (!(0.0 < v->max_tilt && v->max_tilt < 0.5 * QF_PI))
        return mk_fail(err, "max_tilt = %s: must lie in (0, pi/2)", MK_REPR(v->max_tilt));
    if (qf_check_allocation(v->allocation, err)) return 1;
    /* reset: every state zero (the framework zeroed *s), no previous sample */
    s->has_prev = 0;
    s->prev_dt = 0.0;
    return 0;
}

int mk_step(MkVars *v, struct MkState *s, double t, double dt, MkError *err) {
    double meas[QF_N_MEAS], ref[QF_N_REF];
    if (qf_controller_inputs(v, t, meas, ref, err)) return 1;
    const double m = v->mass_hat, g = v->g;
    const double kxy = v->Kp_xy, kz = v->Kp_z, kpv = v->Kp_vxy, kdv = v->Kd_vxy, kpvz = v->Kp_vz,
                 kdvz = v->Kd_vz, ka = v->Kp_att, kyaw = v->Kp_yaw, kpr = v->Kp_rate_rp,
                 kdr = v->Kd_rate_rp, kpry = v->Kp_rate_yaw, kdry = v->Kd_rate_yaw,
                 lim_w = v->I_lim_rate, tau_d = v->tau_d, max_tilt = v->max_tilt;
    const double x = meas[M_X], y = meas[M_Y], z = meas[M_Z], vx = meas[M_VX], vy = meas[M_VY],
                 vz = meas[M_VZ], ph = meas[M_PHI], th = meas[M_THETA], ps = meas[M_PSI],
                 wp = meas[M_P], wq = meas[M_Q], wr = meas[M_R];
    const double xr = ref[R_X], yr = ref[R_Y], zr = ref[R_Z], psr = ref[R_PSI], vxr = ref[R_VX],
                 vyr = ref[R_VY], vzr = ref[R_VZ], psdr = ref[R_PSI_DOT], axr = ref[R_AX],
                 ayr = ref[R_AY], azr = ref[R_AZ], psddr = ref[R_PSI_DDOT];
    double *iv = s->iv, *iw = s->iw, *dv = s->dv, *dw = s->dw;
    /* derivative terms: first-order low-pass of the finite differences since the previous sample */
    const double pdt = s->prev_dt;
    if (s->has_prev && pdt > 0.0) {
        const double *prev = s->prev;
        const double a = pdt / (tau_d + pdt);
        const double ipdt = 1.0 / pdt;
        dv[0] += a * ((vx - prev[0]) * ipdt - dv[0]);
        dv[1] += a * ((vy - prev[1]) * ipdt - dv[1]);
        dv[2] += a * ((vz - prev[2]) * ipdt - dv[2]);
        dw[0] += a * ((wp - prev[3]) * ipdt - dw[0]);
        dw[1] += a * ((wq - prev[4]) * ipdt - dw[1]);
        dw[2] += a * ((wr - prev[5]) * ipdt - dw[2]);
    }
    s->prev[0] = vx, s->prev[1] = vy, s->prev[2] = vz, s->prev[3] = wp, s->prev[4] = wq, s->prev[5] = wr;
    s->has_prev = 1;
    s->prev_dt = dt;

    /* 1. position P + velocity feedforward */
    const double evx = vxr + kxy * (xr - x) - vx;
    const double evy = vyr + kxy * (yr - y) - vy;
    const double evz = vzr + kz * (zr - z) - vz;
    /* 2. velocity PID + acceleration feedforward */
    const double ax = axr + kpv * evx + iv[0] - kdv * dv[0];
    const double ay = ayr + kpv * evy + iv[1] - kdv * dv[1];
    const double az = azr + kpvz * evz + iv[2] - kdvz * dv[2];
    /* 3. attitude from the acceleration (S9)-(S10); thrust projected on the body axis */
    double phr, thr;
    qf_attitude_from_acceleration(ax, ay, az, psr, m, g, max_tilt, &phr, &thr);
    const double cph = cos(ph), sph = sin(ph), cth = cos(th), sth = sin(th);
    const double cps = cos(ps), sps = sin(ps);
    double u1 = m * (-ax * (cps * sth * cph + sps * sph) - ay * (sps * sth * cph - cps * sph)
                     + (g - az) * cth * cph);
    const double hover_min = 0.1 * v->mass_hat * v->g;
    if (u1 < hover_min) u1 = hover_min;
    /* 4. attitude P -> Euler-rate setpoints -> body rates (inverse of (3)) */
    const double phd = ka * (phr - ph);
    const double thd = ka * (thr - th);
    const double psd = psdr + kyaw * qf_wrap_angle(psr - ps);
    const double ewp = phd - sth * psd - wp;
    const double ewq = cph * thd + sph * cth * psd - wq;
    const double ewr = -sph * thd + cph * cth * psd - wr;
    /* 5. rate PID -> moments */
    const double Ixx = v->Ixx_hat, Iyy = v->Iyy_hat, Izz = v->Izz_hat;
    const double u2 = Ixx * (kpr * ewp + iw[0] - kdr * dw[0]);
    const double u3 = Iyy * (kpr * ewq + iw[1] - kdr * dw[1]);
    const double u4 = Izz * (kpry * ewr + iw[2] - kdry * dw[2] + psddr);

    /* integrate the integrators across [t, t + dt] (clamped: anti-windup) */
    iv[0] = clamp(iv[0] + v->Ki_vxy * evx * dt, v->I_lim_vxy);
    iv[1] = clamp(iv[1] + v->Ki_vxy * evy * dt, v->I_lim_vxy);
    iv[2] = clamp(iv[2] + v->Ki_vz * evz * dt, v->I_lim_vz);
    iw[0] = clamp(iw[0] + v->Ki_rate_rp * ewp * dt, lim_w);
    iw[1] = clamp(iw[1] + v->Ki_rate_rp * ewq * dt, lim_w);
    iw[2] = clamp(iw[2] + v->Ki_rate_yaw * ewr * dt, lim_w);
    return qf_controller_outputs(v, u1, u2, u3, u4, phr, thr, v->allocation == 1, err);
}
