/**
 * @file cbsim_hyd.h
 * @brief Internal adapter between cbsim and the hydraulic actuator library cbhyd
 *        (hil/hydraulics/). cbsim_hyd.c is compiled with CBSIM_HAVE_CBHYD when that library is
 *        part of the build, otherwise it is a stub that reports "unavailable". Keeping every
 *        call into cbhyd here isolates cbsim from changes of that API.
 */
#ifndef CBSIM_HYD_H
#define CBSIM_HYD_H

typedef struct cbsim_hydbank cbsim_hydbank_t;

/** Output of one actuator for one physics step. */
typedef struct {
    double tau_Nm; /**< joint torque */
    double rod_force_N;
    double sensor_force_N; /**< the joint's force sensor: rod force * sensor gain g(q) */
    double p_a_Pa, p_b_Pa;
    double spool; /**< valve spool position / rated opening */
} cbsim_hyd_out_t;

/** 1 when built against cbhyd. */
int cbsim_hyd_available(void);
/** Creates the 34 actuators at posture q_rad (default parameters). NULL if unavailable. */
cbsim_hydbank_t *cbsim_hyd_create(const double *q_rad);
void cbsim_hyd_free(cbsim_hydbank_t *bank);
/** Model error (cbsim_model_error_t): restart every actuator at rest with supply pressure
 *  supply_Pa (0: the model's) and the spool bandwidth x bandwidth_scale. 0, or -1 if refused. */
int cbsim_hyd_set_model(cbsim_hydbank_t *bank, double supply_Pa, double bandwidth_scale);
/** Advances actuator j by dt_s with valve current i_A at joint state (q, dq). */
int cbsim_hyd_step(cbsim_hydbank_t *bank, int j, double dt_s, double i_A, double q_rad,
                   double dq_rad_s, cbsim_hyd_out_t *out);
/** Fault injection (issue 11) on actuator j: supply pressure (Pa, absolute), valve null shift
 *  (fraction of the rated current added to every command), spool frozen where it is (1) or
 *  free (0), the valve's internal leakage times leak_scale (1: nominal). Returns 0, or -1 if
 *  unavailable / bad values. */
int cbsim_hyd_set_fault(cbsim_hydbank_t *bank, int j, double supply_Pa, double null_shift_frac,
                        int spool_frozen, double leak_scale);
/** Nominal supply pressure of the actuators (Pa); 0 if unavailable. */
double cbsim_hyd_nominal_supply_Pa(void);
/** Rod force that produces joint torque tau at angle q (tau / (dL/dq)); 0 if unavailable. */
int cbsim_hyd_rod_force(int j, double q_rad, double tau_Nm, double *rod_force_N);
/** Force-sensor reading (rod load cell or load pin, paper §IV-A L2/L3) for the joint torque
 *  tau at angle q: (tau / (dL/dq)) g(q); 0 and -1 if unavailable. */
int cbsim_hyd_sensor_force(int j, double q_rad, double tau_Nm, double *sensor_N);
/** dL/dq (m/rad) of actuator j at q; returns 0 on success, -1 if unavailable. */
int cbsim_hyd_moment_arm(int j, double q_rad, double *dL_dq_m);

#endif /* CBSIM_HYD_H */
