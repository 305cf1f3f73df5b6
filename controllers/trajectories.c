/* trajectories.c -- C twin of controllers/trajectories.py: the reference trajectories
 * (hover, the paper's cylindrical spiral, circle, the flight-test mission) with analytic
 * derivatives up to snap.  Same checks in the same order, same operations in the same
 * order (Python's `x ** n` is pow(x, n)); see the Python module for the model and
 * fmus/c/README.md for the contract.  Variables (MkVars): the table of fmus/trajectory_fmu.py. */
#include <math.h>

#include "mk_model.h"

#define N_REF 18
enum { HOVER = 0, SPIRAL = 1, CIRCLE = 2, MISSION = 3 };

/* a polynomial (low order first) and its first four derivatives, as _derivatives() builds them */
typedef struct { int n[5]; double c[5][10]; } Poly;

typedef struct {   /* RestToRest */
    double a[3], d[3], t0, T, yaw;
    double before[N_REF], after[N_REF];
} R2R;

typedef struct { double cx, cy, a0, R, V, W, T, t0, yaw; } Helix;

struct MkState {
    int kind;
    Poly H, G;
    R2R first, descent;   /* hover or take-off; the mission's descent */
    Helix helix;          /* spiral or circle */
    double t_descent, t_circle;
};
const size_t mk_state_size = sizeof(struct MkState);

static void derivatives(Poly *p, const double *coeffs, int n) {
    p->n[0] = n;
    for (int k = 0; k < n; k++) p->c[0][k] = coeffs[k];
    for (int d = 1; d < 5; d++) {
        int m = p->n[d - 1] - 1;
        if (m < 1) {
            p->n[d] = 1;
            p->c[d][0] = 0.0;
            continue;
        }
        p->n[d] = m;
        for (int k = 1; k <= m; k++) p->c[d][k - 1] = (double)k * p->c[d - 1][k];
    }
}

static double horner(const Poly *p, int d, double s) {
    double v = 0.0;
    for (int k = p->n[d] - 1; k >= 0; k--) v = v * s + p->c[d][k];
    return v;
}

static void blend(const Poly *p, double s, double scale, double dt, double h[5]) {
    h[0] = scale * horner(p, 0, s);
    h[1] = scale * horner(p, 1, s) / dt;
    h[2] = scale * horner(p, 2, s) / pow(dt, 2.0);
    h[3] = scale * horner(p, 3, s) / pow(dt, 3.0);
    h[4] = scale * horner(p, 4, s) / pow(dt, 4.0);
}

static void r2r_init(R2R *r, const double a[3], const double b[3], double t0, double duration, double yaw) {
    for (int i = 0; i < 3; i++) {
        r->a[i] = a[i];
        r->d[i] = b[i] - a[i];
        r->before[i] = a[i];
        r->after[i] = b[i];
    }
    r->t0 = t0, r->T = duration, r->yaw = yaw;
    r->before[3] = r->after[3] = yaw;
    for (int i = 4; i < N_REF; i++) r->before[i] = r->after[i] = 0.0;
}

static void r2r_at(const R2R *r, const Poly *H, double t, double out[N_REF]) {
    double s = (t - r->t0) / r->T, h[5];
    const double *src = s <= 0.0 ? r->before : (s >= 1.0 ? r->after : NULL);
    if (src != NULL) {
        for (int i = 0; i < N_REF; i++) out[i] = src[i];
        return;
    }
    blend(H, s, 1.0, r->T, h);
    const double dx = r->d[0], dy = r->d[1], dz = r->d[2];
    const double o[N_REF] = {r->a[0] + dx * h[0], r->a[1] + dy * h[0], r->a[2] + dz * h[0], r->yaw,
                             dx * h[1], dy * h[1], dz * h[1], 0.0,
                             dx * h[2], dy * h[2], dz * h[2], 0.0,
                             dx * h[3], dy * h[3], dz * h[3],
                             dx * h[4], dy * h[4], dz * h[4]};
    for (int i = 0; i < N_REF; i++) out[i] = o[i];
}

static void helix_init(Helix *x, double x0, double y0, double altitude0, double radius, double speed,
                       double climb_rate, double ramp_time, double t0, double yaw) {
    x->cx = x0, x->cy = y0 + radius, x->a0 = altitude0;
    x->R = radius, x->V = speed, x->W = climb_rate, x->T = ramp_time, x->t0 = t0, x->yaw = yaw;
}

static void helix_at(const Helix *x, const Poly *G, double t, double out[N_REF]) {
    double tau = t - x->t0, T = x->T, u0, u1, u2, u3, u4;
    if (tau <= 0.0) {
        u0 = u1 = u2 = u3 = u4 = 0.0;
    } else if (tau < T) {
        double s = tau / T;
        u0 = T * horner(G, 0, s);
        u1 = horner(G, 1, s);
        u2 = horner(G, 2, s) / T;
        u3 = horner(G, 3, s) / (T * T);
        u4 = horner(G, 4, s) / (T * T * T);
    } else {
        u0 = tau - 0.5 * T, u1 = 1.0, u2 = 0.0, u3 = 0.0, u4 = 0.0;
    }
    const double R = x->R, V = x->V, W = x->W;
    const double s0 = V * u0, s1 = V * u1, s2 = V * u2, s3 = V * u3, s4 = V * u4;
    const double th = s0 / R;
    const double c = cos(th), sn = sin(th);
    const double ir = 1.0 / R;
    const double r2 = s2, i2 = s1 * s1 * ir;
    const double r3 = s3 - pow(s1, 3.0) * ir * ir, i3 = 3.0 * s1 * s2 * ir;
    const double r4 = s4 - 6.0 * s1 * s1 * s2 * ir * ir;
    const double i4 = (3.0 * s2 * s2 + 4.0 * s1 * s3) * ir - pow(s1, 4.0) * pow(ir, 3.0);
    const double o[N_REF] = {x->cx + R * sn, x->cy - R * c, -(x->a0 + W * u0), x->yaw,
                             s1 * c, s1 * sn, -W * u1, 0.0,
                             r2 * c - i2 * sn, r2 * sn + i2 * c, -W * u2, 0.0,
                             r3 * c - i3 * sn, r3 * sn + i3 * c, -W * u3,
                             r4 * c - i4 * sn, r4 * sn + i4 * c, -W * u4};
    for (int i = 0; i < N_REF; i++) out[i] = o[i];
}

static void reference(const struct MkState *s, double t, double out[N_REF]) {
    switch (s->kind) {
    case HOVER: r2r_at(&s->first, &s->H, t, out); break;
    case MISSION:
        if (t < s->t_descent) r2r_at(&s->first, &s->H, t, out);
        else if (t < s->t_circle) r2r_at(&s->descent, &s->H, t, out);
        else helix_at(&s->helix, &s->G, t, out);
        break;
    default: helix_at(&s->helix, &s->G, t, out);
    }
}

static void publish(MkVars *v, const struct MkState *s, double t) {
    double r[N_REF];
    reference(s, t, r);
    v->x_ref = r[0], v->y_ref = r[1], v->z_ref = r[2], v->psi_ref = r[3];
    v->vx_ref = r[4], v->vy_ref = r[5], v->vz_ref = r[6], v->psi_dot_ref = r[7];
    v->ax_ref = r[8], v->ay_ref = r[9], v->az_ref = r[10], v->psi_ddot_ref = r[11];
    v->jx_ref = r[12], v->jy_ref = r[13], v->jz_ref = r[14];
    v->sx_ref = r[15], v->sy_ref = r[16], v->sz_ref = r[17];
}

/* modelkit.schema.checked: the parameter must be finite (and > 0 or >= 0) */
enum { FINITE = 0, POSITIVE = 1, NONNEG = 2 };
static int bad(double v, int need) {
    return !isfinite(v) || (need == POSITIVE && v <= 0.0) || (need == NONNEG && v < 0.0);
}
#define CHECK(field, need)                                                                              \
    do {                                                                                                \
        if (bad(v->field, need))                                                                        \
            return mk_fail(err, "%s = %s: must be %s", #field, MK_REPR(v->field),                       \
                           need == POSITIVE ? "> 0" : (need == NONNEG ? ">= 0" : "finite"));            \
    } while (0)

int mk_setup(MkVars *v, struct MkState *s, double t0, MkError *err) {
    static const double Hc[10] = {0, 0, 0, 0, 0, 126, -420, 540, -315, 70};
    static const double Gc[9] = {0, 0, 0, 0, 0, 7, -14, 10, -2.5};
    const int code = v->trajectory;   /* the Enumeration TrajectoryKind */
    derivatives(&s->H, Hc, 10);
    derivatives(&s->G, Gc, 9);
    if (!(code == 0 || code == 1 || code == 2 || code == 3))
        return mk_fail(err, "trajectory = %d: unknown trajectory code; use 0 = hover, 1 = spiral, 2 = circle, "
                       "3 = mission", code);
    s->kind = code;
    CHECK(yaw, FINITE);
    CHECK(start_x, FINITE);
    CHECK(start_y, FINITE);
    CHECK(start_altitude, FINITE);
    CHECK(speed_ramp_time, POSITIVE);
    const double yaw = v->yaw, x0 = v->start_x, y0 = v->start_y, a0 = v->start_altitude;
    const double ramp = v->speed_ramp_time;
    if (s->kind == HOVER) {
        CHECK(hover_x, FINITE);
        CHECK(hover_y, FINITE);
        CHECK(hover_altitude, FINITE);
        const double goal[3] = {v->hover_x, v->hover_y, -v->hover_altitude}, start[3] = {x0, y0, -a0};
        CHECK(hover_transition_time, NONNEG);
        const double d = v->hover_transition_time;
        if (d == 0.0) r2r_init(&s->first, goal, goal, 0.0, 1.0, yaw);
        else r2r_init(&s->first, start, goal, 0.0, d, yaw);
    } else if (s->kind == SPIRAL) {
        CHECK(spiral_radius, POSITIVE);
        CHECK(spiral_speed, POSITIVE);
        CHECK(spiral_climb_rate, FINITE);
        helix_init(&s->helix, x0, y0, a0, v->spiral_radius, v->spiral_speed, v->spiral_climb_rate, ramp, 0.0, yaw);
    } else {
        CHECK(circle_radius, POSITIVE);
        CHECK(circle_speed, POSITIVE);
        CHECK(circle_altitude, FINITE);
        const double R = v->circle_radius, V = v->circle_speed, a_c = v->circle_altitude;
        if (s->kind == CIRCLE) {
            helix_init(&s->helix, x0, y0, a_c, R, V, 0.0, ramp, 0.0, yaw);
        } else {
            CHECK(mission_takeoff_altitude, FINITE);
            CHECK(mission_takeoff_time, POSITIVE);
            CHECK(mission_descent_start, FINITE);
            CHECK(mission_descent_time, POSITIVE);
            const double a_t = v->mission_takeoff_altitude, t_t = v->mission_takeoff_time;
            const double t_d = v->mission_descent_start, d_d = v->mission_descent_time;
            if (t_d < t_t)
                return mk_fail(err, "mission_descent_start = %s: must be >= mission_takeoff_time = %s",
                               MK_REPR(t_d), MK_REPR(t_t));
            const double ground[3] = {x0, y0, -a0}, hold[3] = {x0, y0, -a_t}, low[3] = {x0, y0, -a_c};
            r2r_init(&s->first, ground, hold, 0.0, t_t, yaw);
            r2r_init(&s->descent, hold, low, t_d, d_d, yaw);
            helix_init(&s->helix, x0, y0, a_c, R, V, 0.0, ramp, t_d + d_d, yaw);
            s->t_descent = t_d;
            s->t_circle = t_d + d_d;
        }
    }
    publish(v, s, t0);
    return 0;
}

MK_TIME_SIGNAL_STEP(publish)   /* outputs at t, held over [t, t + h) */
