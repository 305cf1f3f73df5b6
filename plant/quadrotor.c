/* quadrotor.c -- C twin of plant/quadrotor.py (Quadrotor): the rigid quadrotor with thin-disc
 * propellers, equations (1)-(7) of the paper, motor lag, linear drag, the payload drop (S2)
 * splitting the step, the ground plane, RK4 with n = ceil(dt / h_max) equal substeps.
 * Same checks in the same order and the same floating-point operations in the same order as
 * the Python model (Quadrotor.derivatives, _integrate), so the outputs are bit-identical.  See plant/quadrotor.py for the model, plant/README.md for the
 * conventions and fmus/c/README.md for the contract.  Variables (MkVars): the table of
 * fmus/quadrotor_plant_fmu.py. */
#include <math.h>

#include "mk_model.h"

#define PI 3.141592653589793   /* math.pi */
#define THETA_LIMIT (0.5 * PI - 1e-6)

static const char *const STATE_NAMES[16] = {
    "x", "y", "z", "u_body", "v_body", "w_body", "phi", "theta", "psi",
    "p", "q", "r", "Omega1", "Omega2", "Omega3", "Omega4"};
static const char *const INPUT_NAMES[8] = {"T1", "T2", "T3", "T4", "eta1", "eta2", "eta3", "eta4"};

struct MkState {
    double s[16];                 /* x y z u v w phi theta psi p q r Omega1..4 (body velocity) */
    double m, Ixx, Iyy, Izz;      /* current mass properties (change at the payload drop) */
    int dropped, has_rc;
    double minv[6][6];            /* inverse mass matrix of (4)-(5) when r_C != 0 */
    double thrust_cmd[4], eta[4]; /* held inputs, clipped */
};
const size_t mk_state_size = sizeof(struct MkState);

/* Gauss-Jordan with partial pivoting: plant.quadrotor._inverse; returns 1 if a pivot is 0 */
static int inverse6(const double M[6][6], double out[6][6]) {
    double a[6][12];
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 12; j++) a[i][j] = j < 6 ? M[i][j] : (i == j - 6 ? 1.0 : 0.0);
    for (int c = 0; c < 6; c++) {
        int piv = c;
        double best = fabs(a[c][c]);
        for (int r = c + 1; r < 6; r++)
            if (fabs(a[r][c]) > best) piv = r, best = fabs(a[r][c]);
        if (best == 0.0) return 1;
        for (int j = 0; j < 12; j++) {
            double t = a[c][j];
            a[c][j] = a[piv][j];
            a[piv][j] = t;
        }
        double d = a[c][c];
        for (int j = 0; j < 12; j++) a[c][j] = a[c][j] / d;
        for (int r = 0; r < 6; r++) {
            if (r == c) continue;
            double f = a[r][c];
            for (int j = 0; j < 12; j++) a[r][j] = a[r][j] - f * a[c][j];
        }
    }
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) out[i][j] = a[i][j + 6];
    return 0;
}

/* Quadrotor._set_mass */
static int set_mass(const MkVars *v, struct MkState *s, double m, double Ixx, double Iyy, double Izz,
                    MkError *err) {
    const double rc[3] = {v->r_Cx, v->r_Cy, v->r_Cz};
    s->m = m, s->Ixx = Ixx, s->Iyy = Iyy, s->Izz = Izz;
    s->has_rc = rc[0] != 0.0 || rc[1] != 0.0 || rc[2] != 0.0;
    if (s->has_rc) {
        const double rx[3][3] = {{0.0, -rc[2], rc[1]}, {rc[2], 0.0, -rc[0]}, {-rc[1], rc[0], 0.0}};
        const double I[3] = {Ixx, Iyy, Izz};
        double M[6][6];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                M[i][j] = i == j ? m : 0.0;
                M[i][j + 3] = -m * rx[i][j];
                M[i + 3][j] = m * rx[i][j];
                M[i + 3][j + 3] = i == j ? I[i] : 0.0;
            }
        if (inverse6((const double (*)[6])M, s->minv))
            return mk_fail(err, "r_Cx = %s: makes the mass matrix of (4)-(5) singular (inertia "
                           "about A too small for the centre-of-mass offset)", MK_REPR(rc[0]));
    }
    return 0;
}

/* Quadrotor.derivatives: (1), (3), (4), (5) and the mixer (6) */
static void derivatives(const MkVars *p, const struct MkState *st, const double s[16],
                        const double thrusts[4], const double omega_cmd[4], double ds[16]) {
    const double m = st->m, Ixx = st->Ixx, Iyy = st->Iyy, Izz = st->Izz, g = p->g;
    const double u = s[3], v = s[4], w = s[5], ph = s[6], th = s[7], ps = s[8];
    const double wp = s[9], wq = s[10], wr = s[11], O1 = s[12], O2 = s[13], O3 = s[14], O4 = s[15];
    const double cph = cos(ph), sph = sin(ph);
    const double cth = cos(th), sth = sin(th);
    const double cps = cos(ps), sps = sin(ps);
    ds[0] = cps * cth * u + (cps * sth * sph - sps * cph) * v + (cps * sth * cph + sps * sph) * w;
    ds[1] = sps * cth * u + (sps * sth * sph + cps * cph) * v + (sps * sth * cph - cps * sph) * w;
    ds[2] = -sth * u + cth * sph * v + cth * cph * w;
    ds[6] = wp + (sph * wq + cph * wr) * sth / cth;
    ds[7] = cph * wq - sph * wr;
    ds[8] = (sph * wq + cph * wr) / cth;
    const double tau = p->tau_motor;
    double dO[4] = {0.0, 0.0, 0.0, 0.0};
    if (tau > 0.0)
        for (int i = 0; i < 4; i++) dO[i] = (omega_cmd[i] - s[12 + i]) / tau;
    const double I_P = p->I_P;
    const double h = I_P * (O1 - O2 + O3 - O4);
    const double hdot = I_P * (dO[0] - dO[1] + dO[2] - dO[3]);
    /* plant.mixer.wrench_from_thrusts */
    const double T1 = thrusts[0], T2 = thrusts[1], T3 = thrusts[2], T4 = thrusts[3];
    const double u1 = T1 + T2 + T3 + T4, u2 = p->arm_length * (T4 - T2);
    const double u3 = p->arm_length * (T1 - T3), u4 = p->c_T * (-T1 + T2 - T3 + T4);
    const double mg = m * g;
    const double Fgx = -mg * sth, Fgy = mg * cth * sph, Fgz = mg * cth * cph;
    const double Fx = Fgx - p->drag_x * u;
    const double Fy = Fgy - p->drag_y * v;
    const double Fz = Fgz - u1 - p->drag_z * w;
    const double cx = wq * w - wr * v, cy = wr * u - wp * w, cz = wp * v - wq * u;
    const double Mx = u2 - (Izz - Iyy) * wq * wr - wq * h;
    const double My = u3 - (Ixx - Izz) * wp * wr + wp * h;
    const double Mz = u4 - (Iyy - Ixx) * wp * wq - hdot;
    if (!st->has_rc) {
        ds[3] = Fx / m - cx, ds[4] = Fy / m - cy, ds[5] = Fz / m - cz;
        ds[9] = Mx / Ixx, ds[10] = My / Iyy, ds[11] = Mz / Izz;
    } else {
        const double rx = p->r_Cx, ry = p->r_Cy, rz = p->r_Cz;
        const double ax = wq * rz - wr * ry, ay = wr * rx - wp * rz, az = wp * ry - wq * rx;
        const double wwx = wq * az - wr * ay, wwy = wr * ax - wp * az, wwz = wp * ay - wq * ax;
        const double b[6] = {Fx - m * (cx + wwx), Fy - m * (cy + wwy), Fz - m * (cz + wwz),
                             Mx + ry * Fgz - rz * Fgy - m * (ry * cz - rz * cy),
                             My + rz * Fgx - rx * Fgz - m * (rz * cx - rx * cz),
                             Mz + rx * Fgy - ry * Fgx - m * (rx * cy - ry * cx)};
        static const int row[6] = {3, 4, 5, 9, 10, 11};
        for (int i = 0; i < 6; i++) {
            const double *Mi = st->minv[i];
            ds[row[i]] = Mi[0] * b[0] + Mi[1] * b[1] + Mi[2] * b[2] + Mi[3] * b[3] + Mi[4] * b[4]
                         + Mi[5] * b[5];
        }
    }
    for (int i = 0; i < 4; i++) ds[12 + i] = dO[i];
}

/* the stage thrusts of a lagged motor: eta_i k Omega_i^2 of the stage's rotor speeds */
static void lag_thrusts(const struct MkState *st, double k, const double x[16], double thr[4]) {
    for (int i = 0; i < 4; i++) thr[i] = st->eta[i] * k * x[12 + i] * x[12 + i];
}

/* Quadrotor._integrate */
static int integrate(const MkVars *p, struct MkState *st, double dt, MkError *err) {
    double nd = ceil(dt / p->h_max - 1e-9);
    const long long n = nd < 1.0 ? 1 : (long long)nd;
    const double h = dt / (double)n;
    const double k = p->k_thrust;
    double omega_cmd[4], thr[4];
    for (int i = 0; i < 4; i++) omega_cmd[i] = sqrt(st->thrust_cmd[i] / k);
    double *s = st->s;
    const int ideal = p->tau_motor == 0.0;
    const int ground = p->ground_contact != 0;   /* a Boolean: 0 / 1 */
    if (ideal) {
        for (int i = 0; i < 4; i++) s[12 + i] = omega_cmd[i];
        for (int i = 0; i < 4; i++) thr[i] = st->eta[i] * k * omega_cmd[i] * omega_cmd[i];
    }
    double k1[16], k2[16], k3[16], k4[16], x[16], s0[16];
    const double hh = 0.5 * h;
    for (long long step = 0; step < n; step++) {
        for (int i = 0; i < 16; i++) s0[i] = s[i];
        if (!ideal) lag_thrusts(st, k, s, thr);
        derivatives(p, st, s, thr, omega_cmd, k1);
        for (int i = 0; i < 16; i++) x[i] = s[i] + hh * k1[i];
        if (!ideal) lag_thrusts(st, k, x, thr);
        derivatives(p, st, x, thr, omega_cmd, k2);
        for (int i = 0; i < 16; i++) x[i] = s[i] + hh * k2[i];
        if (!ideal) lag_thrusts(st, k, x, thr);
        derivatives(p, st, x, thr, omega_cmd, k3);
        for (int i = 0; i < 16; i++) x[i] = s[i] + h * k3[i];
        if (!ideal) lag_thrusts(st, k, x, thr);
        derivatives(p, st, x, thr, omega_cmd, k4);
        const double h6 = h / 6.0;
        for (int i = 0; i < 16; i++) s[i] = s[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if (fabs(s[7]) >= THETA_LIMIT)
            return mk_fail(err, "theta = %s: pitch reached +-pi/2, where the Euler kinematics (3) "
                           "is singular", MK_REPR(s[7]));
        if (s[2] > 0.0 && ground) {   /* Quadrotor._ground_contact */
            if (s0[2] >= 0.0) s[0] = s0[0], s[1] = s0[1];
            s[2] = 0.0;
            s[3] = s[4] = s[5] = 0.0;
        }
    }
    for (int i = 0; i < 16; i++)
        if (!isfinite(s[i]))
            return mk_fail(err, "%s = %s: state became non-finite", STATE_NAMES[i], MK_REPR(s[i]));
    return 0;
}

/* Quadrotor._drop_payload */
static int drop_payload(const MkVars *p, struct MkState *st, MkError *err) {
    st->dropped = 1;
    return set_mass(p, st, p->mass - p->payload_mass, p->Ixx - p->payload_Ixx,
                    p->Iyy - p->payload_Iyy, p->Izz - p->payload_Izz, err);
}

/* Quadrotor.outputs */
static void publish(MkVars *v, const struct MkState *st) {
    const double *s = st->s;
    const double ph = s[6], th = s[7], ps = s[8], u = s[3], w_ = s[5], vv = s[4];
    const double cph = cos(ph), sph = sin(ph);
    const double cth = cos(th), sth = sin(th);
    const double cps = cos(ps), sps = sin(ps);
    v->x = s[0], v->y = s[1], v->z = s[2];
    v->vx = cps * cth * u + (cps * sth * sph - sps * cph) * vv + (cps * sth * cph + sps * sph) * w_;
    v->vy = sps * cth * u + (sps * sth * sph + cps * cph) * vv + (sps * sth * cph - cps * sph) * w_;
    v->vz = -sth * u + cth * sph * vv + cth * cph * w_;
    v->phi = ph, v->theta = th, v->psi = ps;
    v->p = s[9], v->q = s[10], v->r = s[11];
    v->Omega1 = s[12], v->Omega2 = s[13], v->Omega3 = s[14], v->Omega4 = s[15];
    v->m_total = st->m;
}

/* validate_parameters: every check in the Python twin's order */
static int validate(const MkVars *p, MkError *err) {
#define QF_FINITE(name, type, causality, start) \
    if (causality == MK_PARAMETER && type == MK_REAL && !isfinite((double)p->name)) /* Booleans: 0 / 1 */ \
        return mk_fail(err, #name " = %s: must be a finite number", MK_REPR((double)p->name));
    MK_VARIABLES(QF_FINITE)
#undef QF_FINITE
    const struct { const char *name; double v; } positive[] = {
        {"mass", p->mass}, {"Ixx", p->Ixx}, {"Iyy", p->Iyy}, {"Izz", p->Izz},
        {"arm_length", p->arm_length}, {"k_thrust", p->k_thrust}, {"T_max", p->T_max},
        {"h_max", p->h_max}};
    for (size_t i = 0; i < sizeof positive / sizeof positive[0]; i++)
        if (positive[i].v <= 0.0)
            return mk_fail(err, "%s = %s: must be > 0", positive[i].name, MK_REPR(positive[i].v));
    const struct { const char *name; double v; } nonneg[] = {
        {"c_T", p->c_T}, {"I_P", p->I_P}, {"tau_motor", p->tau_motor}, {"drag_x", p->drag_x},
        {"drag_y", p->drag_y}, {"drag_z", p->drag_z}, {"payload_mass", p->payload_mass},
        {"payload_Ixx", p->payload_Ixx}, {"payload_Iyy", p->payload_Iyy},
        {"payload_Izz", p->payload_Izz}};
    for (size_t i = 0; i < sizeof nonneg / sizeof nonneg[0]; i++)
        if (nonneg[i].v < 0.0)
            return mk_fail(err, "%s = %s: must be >= 0", nonneg[i].name, MK_REPR(nonneg[i].v));
    if (p->payload_mass >= p->mass)
        return mk_fail(err, "payload_mass = %s: must be < mass = %s", MK_REPR(p->payload_mass),
                       MK_REPR(p->mass));
    const struct { const char *axis; double pv, v; } inertia[] = {
        {"xx", p->payload_Ixx, p->Ixx}, {"yy", p->payload_Iyy, p->Iyy}, {"zz", p->payload_Izz, p->Izz}};
    for (int i = 0; i < 3; i++)
        if (inertia[i].pv >= inertia[i].v)
            return mk_fail(err, "payload_I%s = %s: must be < I%s = %s", inertia[i].axis,
                           MK_REPR(inertia[i].pv), inertia[i].axis, MK_REPR(inertia[i].v));
    /* ground_contact is a Boolean (the framework stores 0 / 1): validate_parameters' 0-or-1 check
       cannot fail here */
    if (fabs(p->theta0) >= THETA_LIMIT)
        return mk_fail(err, "theta0 = %s: pitch must lie in (-pi/2, pi/2): (3) is singular there",
                       MK_REPR(p->theta0));
    return 0;
}

/* Quadrotor.__init__ + reset, then the adapter publishes the outputs */
int mk_setup(MkVars *v, struct MkState *s, double t0, MkError *err) {
    (void)t0;
    if (validate(v, err)) return 1;
    s->dropped = 0;
    if (set_mass(v, s, v->mass, v->Ixx, v->Iyy, v->Izz, err)) return 1;
    const double ph = v->phi0, th = v->theta0, ps = v->psi0;
    const double cph = cos(ph), sph = sin(ph);
    const double cth = cos(th), sth = sin(th);
    const double cps = cos(ps), sps = sin(ps);
    const double vx = v->vx0, vy = v->vy0, vz = v->vz0;
    const double init[16] = {
        v->x0, v->y0, v->z0,
        cps * cth * vx + sps * cth * vy + -sth * vz,
        (cps * sth * sph - sps * cph) * vx + (sps * sth * sph + cps * cph) * vy + cth * sph * vz,
        (cps * sth * cph + sps * sph) * vx + (sps * sth * cph - cps * sph) * vy + cth * cph * vz,
        ph, th, ps, v->p0, v->q0, v->r0, 0.0, 0.0, 0.0, 0.0};
    for (int i = 0; i < 16; i++) s->s[i] = init[i];
    for (int i = 0; i < 4; i++) s->thrust_cmd[i] = 0.0, s->eta[i] = 1.0;
    publish(v, s);
    return 0;
}

/* Quadrotor.set_inputs */
static int set_inputs(const MkVars *v, struct MkState *s, MkError *err) {
    const double in[8] = {v->T1, v->T2, v->T3, v->T4, v->eta1, v->eta2, v->eta3, v->eta4};
    const double tot = in[0] + in[1] + in[2] + in[3] + in[4] + in[5] + in[6] + in[7];
    if (tot - tot != 0.0)
        for (int i = 0; i < 8; i++)
            if (!isfinite(in[i]))
                return mk_fail(err, "%s = %s: input must be finite", INPUT_NAMES[i], MK_REPR(in[i]));
    const double Tmax = v->T_max;
    for (int i = 0; i < 4; i++) {   /* min(max(T, 0), T_max), min(max(eta, 0), 1) written out */
        double T = 0.0 > in[i] ? 0.0 : in[i];
        s->thrust_cmd[i] = Tmax < T ? Tmax : T;
        double e = 0.0 > in[4 + i] ? 0.0 : in[4 + i];
        s->eta[i] = 1.0 < e ? 1.0 : e;
    }
    return 0;
}

/* the adapter's step: set_inputs, Quadrotor.step, publish */
int mk_step(MkVars *v, struct MkState *s, double t, double dt, MkError *err) {
    if (set_inputs(v, s, err)) return 1;
    if (!(dt > 0.0 && isfinite(dt)))
        return mk_fail(err, "step_size = %s: communication step must be finite and > 0", MK_REPR(dt));
    const double t_end = t + dt;
    const double td = v->payload_drop_time;
    if (td >= 0.0 && !s->dropped && t < td && td <= t_end) {
        if (td > t && integrate(v, s, td - t, err)) return 1;
        if (drop_payload(v, s, err)) return 1;
        if (t_end > td && integrate(v, s, t_end - td, err)) return 1;
    } else {
        if (integrate(v, s, dt, err)) return 1;
        if (td >= 0.0 && !s->dropped && td <= t && drop_payload(v, s, err)) return 1;
    }
    publish(v, s);
    return 0;
}
