/* adaptation.h -- C twin of controllers/adaptation.py: the smooth projection operator (scalar
 * form on an interval) and one RK4 step of theta' = Proj(theta, raw law - leakage), shared by
 * mrac.c (33) and asmc.c (41)-(42).  Same operations in the same order as the Python. */
#ifndef QF_CONTROLLERS_ADAPTATION_H
#define QF_CONTROLLERS_ADAPTATION_H

#include "mk_model.h"

/* adaptation.interval: (c, lo_in, hi_in, (1+eps)/(eps r^2), 1/eps, lo, hi) */
typedef struct { double c, lo_in, hi_in, a, ie, lo, hi; } QfInterval;

/* adaptation.interval; returns 0 or mk_fail (empty or non-finite interval, eps <= 0) */
MK_INTERNAL int qf_interval(double lo, double hi, double eps, QfInterval *b, MkError *err);
/* adaptation.proj1: scalar Proj(theta, y) on the interval b */
MK_INTERNAL double qf_proj1(double theta, double y, const QfInterval *b);
/* adaptation.rk4_proj: one RK4 step of theta' = Proj(theta, r_k - lam (theta - theta0)), clipped */
MK_INTERNAL double qf_rk4_proj(double theta, const double rates[4], double lam, double theta0,
                               const QfInterval *b, double dt);

/* adaptation.check_bound_parameters (projection, init_value: Booleans): with projection on, every
 * factor > 1, proj_eps and every bound > 0 (in this order), the initialisation switch on */
typedef struct { const char *name; double value; } QfNamedValue;
MK_INTERNAL int qf_check_bound_parameters(int projection, const QfNamedValue *factors, int n_factors,
                                          double proj_eps, const QfNamedValue *bounds, int n_bounds,
                                          const char *init_name, int init_value, MkError *err);
#endif
