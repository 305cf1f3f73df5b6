/* adaptation.c -- C twin of controllers/adaptation.py (see adaptation.h). */
#include <math.h>

#include "adaptation.h"

int qf_interval(double lo, double hi, double eps, QfInterval *b, MkError *err) {
    if (!(isfinite(lo) && isfinite(hi)) || !(hi > lo))
        return mk_fail(err, "empty or non-finite interval [%s, %s]", MK_REPR(lo), MK_REPR(hi));
    if (!(eps > 0.0))
        return mk_fail(err, "eps = %s: the boundary layer of the projection must be > 0", MK_REPR(eps));
    const double c = 0.5 * (lo + hi), r = 0.5 * (hi - lo);
    const double r0 = r / sqrt(1.0 + eps);
    b->c = c;
    b->lo_in = c - r0;
    b->hi_in = c + r0;
    b->a = (1.0 + eps) / (eps * r * r);
    b->ie = 1.0 / eps;
    b->lo = lo;
    b->hi = hi;
    return 0;
}

double qf_proj1(double theta, double y, const QfInterval *b) {
    if (b->lo_in <= theta && theta <= b->hi_in) return y;
    const double d = theta - b->c;
    if (d * y <= 0.0) return y;
    return y * (1.0 + b->ie - b->a * d * d);
}

double qf_rk4_proj(double theta, const double rates[4], double lam, double theta0, const QfInterval *b,
                   double dt) {
    const double r1 = rates[0], r2 = rates[1], r3 = rates[2], r4 = rates[3];
    if (lam == 0.0 && r1 == r2 && r2 == r3 && r3 == r4) {
        const double out = theta + dt * r1;
        if (b->lo_in <= theta && theta <= b->hi_in && b->lo_in <= out && out <= b->hi_in) return out;
    }
    const double h2 = 0.5 * dt;
    const double k1 = qf_proj1(theta, r1 - lam * (theta - theta0), b);
    const double t2 = theta + h2 * k1;
    const double k2 = qf_proj1(t2, r2 - lam * (t2 - theta0), b);
    const double t3 = theta + h2 * k2;
    const double k3 = qf_proj1(t3, r3 - lam * (t3 - theta0), b);
    const double t4 = theta + dt * k3;
    const double k4 = qf_proj1(t4, r4 - lam * (t4 - theta0), b);
    const double out = theta + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    return out < b->lo ? b->lo : (out > b->hi ? b->hi : out);
}

int qf_check_bound_parameters(int projection, const QfNamedValue *factors, int n_factors, double proj_eps,
                              const QfNamedValue *bounds, int n_bounds, const char *init_name,
                              int init_value, MkError *err) {
    if (!projection) return 0;
    for (int i = 0; i < n_factors; i++)
        if (!(factors[i].value > 1.0))
            return mk_fail(err, "%s = %s: must be > 1 (the estimate's interval is [belief/%s, belief*%s])",
                           factors[i].name, MK_REPR(factors[i].value), factors[i].name, factors[i].name);
    if (!(proj_eps > 0.0))
        return mk_fail(err, "proj_eps = %s: must be > 0 (bound of the projection)", MK_REPR(proj_eps));
    for (int i = 0; i < n_bounds; i++)
        if (!(bounds[i].value > 0.0))
            return mk_fail(err, "%s = %s: must be > 0 (bound of the projection)", bounds[i].name,
                           MK_REPR(bounds[i].value));
    if (!init_value)
        return mk_fail(err, "%s = false with projection = true: the zero initial parameters lie outside the "
                       "projection's intervals; set %s = true or projection = false", init_name, init_name);
    return 0;
}
