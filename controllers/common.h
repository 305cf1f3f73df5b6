/* common.h -- C twin of controllers/common.py (and controllers/outer_example2.py): what every
 * controller twin shares.  The Controller base's checks (every parameter finite, the beliefs
 * positive, the inputs finite), the mixer inversion (6) with its clipping, the Example 2
 * geometry (S6)-(S10) and its PD outer loop, wrap_angle, and Python's min/max/% on floats.
 * Every controller FMU has the common interface (fmus/quadfmu_slave.py, ControllerSlave), so
 * these functions read and write the fields of the generated MkVars that every controller has.
 * Same operations in the same order as the Python (fmus/c/README.md). */
#ifndef QF_CONTROLLERS_COMMON_H
#define QF_CONTROLLERS_COMMON_H

#include "mk_model.h"

#define QF_PI 3.141592653589793   /* math.pi */
#define QF_N_MEAS 16
#define QF_N_REF 12

/* indices into meas[] and ref[] (the order of MEASUREMENTS and REFERENCES) */
enum { M_X, M_Y, M_Z, M_VX, M_VY, M_VZ, M_PHI, M_THETA, M_PSI, M_P, M_Q, M_R, M_O1, M_O2, M_O3, M_O4 };
enum { R_X, R_Y, R_Z, R_PSI, R_VX, R_VY, R_VZ, R_PSI_DOT, R_AX, R_AY, R_AZ, R_PSI_DDOT };

/* Python's max(a, b) / min(a, b): a unless b compares greater / smaller (signed zeros, NaN) */
static inline double qf_pymax(double a, double b) { return b > a ? b : a; }
static inline double qf_pymin(double a, double b) { return b < a ? b : a; }
/* Python's float a % b (CPython float_rem: fmod, result with the sign of b) */
MK_INTERNAL double qf_pymod(double a, double b);
/* common.wrap_angle: a reduced to [-pi, pi) */
MK_INTERNAL double qf_wrap_angle(double a);

/* Controller.__init__: every parameter finite (table order), the beliefs > 0, c_T_hat > 0.
 * Returns 0 or mk_fail with the Python message.  The controller then validates its gains. */
MK_INTERNAL int qf_controller_check_base(const MkVars *v, MkError *err);

/* Controller.step, first part: the inputs as the Python tuples meas (16) and ref (12),
 * each checked finite (the first non-finite one is the error, at t) */
MK_INTERNAL int qf_controller_inputs(const MkVars *v, double t, double meas[QF_N_MEAS],
                                     double ref[QF_N_REF], MkError *err);

/* Controller.step, last part: allocate (inverse of (6), clipped to [0, T_max_hat]; prioritised != 0:
 * common.allocate_prioritised), the wrench of the clipped thrusts, written to T1..T4, u1..u4,
 * phi_ref, theta_ref */
MK_INTERNAL int qf_controller_outputs(MkVars *v, double u1, double u2, double u3, double u4,
                                      double phi_ref, double theta_ref, int prioritised, MkError *err);
/* common.check_allocation: the Enumeration gain allocation (common.Allocation) is 0 or 1 */
MK_INTERNAL int qf_check_allocation(int allocation, MkError *err);

/* common.attitude_from_acceleration: Example 2 (S6)-(S10); returns u1, writes phi, theta */
MK_INTERNAL double qf_attitude_from_acceleration(double ax, double ay, double az, double psi_ref,
                                                 double m_hat, double g, double max_tilt,
                                                 double *phi, double *theta);

/* common.attitude_rates_from_acceleration: (phi_ref', theta_ref') along (ax', ay', az', psi_ref') */
MK_INTERNAL void qf_attitude_rates_from_acceleration(double ax, double ay, double az, double psi_ref,
                                                     double dax, double day, double daz,
                                                     double psi_dot_ref, double g, double max_tilt,
                                                     double *dphi, double *dth);
/* common.horizontal_acceleration_estimate: (ax, ay) implied by the measured attitude */
MK_INTERNAL void qf_horizontal_acceleration_estimate(double phi, double theta, double psi, double az_ref,
                                                     double g, double *ax, double *ay);
/* common.ReferenceJerk: backward difference of (ax_ref, ay_ref, az_ref) between calls */
typedef struct { int has_t; double t; double a[3]; } QfReferenceJerk;
MK_INTERNAL void qf_reference_jerk(QfReferenceJerk *rj, double t, const double ref[QF_N_REF], double j[3]);

/* outer_example2.validate_outer and outer_loop (kp_xy, kd_xy, max_tilt; the Boolean ref_rates
 * needs no check); jerk NULL: the rates are 0 (ref_rates = false) */
MK_INTERNAL int qf_validate_outer(double kp_xy, double kd_xy, double max_tilt, MkError *err);
MK_INTERNAL void qf_outer_loop(const double meas[QF_N_MEAS], const double ref[QF_N_REF], double kp,
                               double kd, double m_hat, double g, double max_tilt, const double *jerk,
                               double *phi_ref, double *theta_ref, double *dphi_ref, double *dtheta_ref);

#endif
