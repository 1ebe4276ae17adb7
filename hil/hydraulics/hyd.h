/**
 * @file hyd.h
 * @brief Hydraulic actuator model of one CB joint (emulator side, double precision, host):
 *        servo valve (2nd-order spool, four-land orifice flow, leakage, saturation) +
 *        double-acting cylinder (two chambers, bulk modulus, chamber + hose volumes, friction)
 *        + crank linkage (exact geometry from the model tables: piston force -> joint torque,
 *        rod length follows the joint angle). See docs/hydraulics.md.
 *
 * Coupling with the rigid-body step (the emulator, every 0.2 ms per joint):
 *     hyd_step(&act, dt, valve_current_A, q, dq, &out);   // state advanced t -> t + dt
 *     dJointAddHingeTorque(hinge, out.tau_Nm);            // applied over the step t -> t + dt
 *     dWorldQuickStep(world, dt);
 * hyd_step integrates the stiff pressure dynamics implicitly in sub-steps (<= max_substep_s)
 * with the joint moving at dq, and returns the torque at the END of the interval: together
 * with ODE's semi-implicit Euler this is a symplectic (energy-neutral) explicit coupling,
 * stable while omega_h * dt < 2 for the hydraulic-stiffness / link-inertia frequency omega_h
 * (largest omega_h * dt over the model is ~0.9, docs/hydraulics.md).
 *
 * Sign conventions: positive current -> positive spool -> supply to chamber A (cap side) ->
 * rod extends; rod force > 0 extends; joint torque = moment_arm * rod force with
 * moment_arm = dL/dq. Pressures are absolute (Pa).
 */
#ifndef HYD_H
#define HYD_H

#include "cb_model.h"
#include "cb_status.h"

/** Every physical parameter of one actuator (defaults: hyd_params_default from the model). */
typedef struct {
    /* linkage (joint frame, zero posture) */
    double axis[3];
    double parent_pin_m[3], child_pin_m[3];
    double q_lower_rad, q_upper_rad;
    /* force sensor (CB_SENSOR_* of cb_model.h): reading = rod force * hyd_params_sensor_gain */
    int sensor;
    double sensor_axis[3];
    /* cylinder */
    double area_a_m2, area_b_m2; /**< cap side (bore), rod side (annulus) */
    double stroke_m;
    double len_retracted_m; /**< rod length at piston position x = 0 */
    double hose_volume_m3;  /**< dead volume per chamber (hose + ports) */
    double bulk_modulus_Pa; /**< effective (oil + entrained air + hose compliance) */
    double viscous_N_s_m;
    double coulomb_N;
    double coulomb_v_eps_m_s; /**< Coulomb friction = coulomb_N tanh(v / v_eps) */
    double piston_mass_kg;    /**< NOT in the torque; see hyd_reflected_inertia_kgm2 */
    /* supply */
    double supply_Pa, tank_Pa;
    /* servo valve (flow control, critically centred 4 lands) */
    double rated_current_A;
    double rated_flow_m3_s; /**< at rated_dp_Pa total drop (two lands), full opening */
    double rated_dp_Pa;
    double spool_bandwidth_hz; /**< spool natural frequency */
    double spool_damping;
    double leakage_m3_s_Pa; /**< laminar conductance of each land (null leakage P->T =
                                 leakage * (ps - pt)) */
    double spool_max;       /**< spool stop, in units of rated opening (1.0) */
    /* numerics */
    double dp_laminar_Pa; /**< orifice law regularisation near zero drop */
    double p_min_Pa;      /**< cavitation floor for the chamber pressures */
    double max_substep_s; /**< pressure/spool sub-step bound */
} hyd_params_t;

typedef struct {
    hyd_params_t p;
    int joint;
    double kv;       /**< flow per land per sqrt(Pa) at full opening */
    double spool;    /**< spool position / rated opening */
    double spool_v;  /**< its rate (1/s) */
    double p_a, p_b; /**< chamber pressures (Pa) */
    double phi[4];   /**< spool transition matrix for sub-step phi_h (cache) */
    double phi_h;
    int spool_frozen; /**< fault injection (valve_stuck): the spool stays where it is */
} hyd_actuator_t;

typedef struct {
    double tau_Nm;         /**< joint torque to apply over the next rigid-body step */
    double rod_force_N;    /**< force the rod passes to the linkage: hydraulic force - friction
                                (what an in-line rod load cell reads) */
    double sensor_force_N; /**< what the joint's force sensor reads: rod_force_N * g(q)
                                (hyd_sensor_gain; = rod_force_N for an in-line rod cell) */
    double hyd_force_N;    /**< p_a A_a - p_b A_b */
    double friction_N;
    double p_a_Pa, p_b_Pa;
    double spool;       /**< spool position / rated opening */
    double flow_a_m3_s; /**< valve flow into chamber A (end of step) */
    double flow_b_m3_s; /**< valve flow into chamber B */
    double rod_length_m, piston_pos_m, rod_vel_m_s;
    double moment_arm_m;
} hyd_output_t;

/** Model defaults for `joint`: geometry, cylinder and valve from cb_model.h (generated from
 *  proto/model/cb_actuators.json), numerics from docs/hydraulics.md. */
cb_status_t hyd_params_default(int joint, hyd_params_t *p);

/** Validate params (NULL = model defaults) and start at rest: spool centred, chamber
 *  pressures balancing the piston (p_b = (ps + pt) / 2, p_a = p_b A_b / A_a: zero force). */
cb_status_t hyd_init(hyd_actuator_t *a, int joint, const hyd_params_t *p);

/** Overwrite the chamber pressures (tests, initial conditions). */
cb_status_t hyd_set_pressures(hyd_actuator_t *a, double p_a_Pa, double p_b_Pa);

/** Advance by dt_s (> 0, typically CB_JOINT_DT_S) with valve current i (A) held, the joint
 *  at q_rad moving at dq_rad_s. Fills *out with the state at the end of the step. */
cb_status_t hyd_step(hyd_actuator_t *a, double dt_s, double valve_current_A, double q_rad,
                     double dq_rad_s, hyd_output_t *out);

/** Exact rod length L(q) = |R(axis, q) child_pin - parent_pin| of the model's joint (m). */
double hyd_rod_length_m(int joint, double q_rad);
/** Exact moment arm dL/dq (m/rad) of the model's joint. */
double hyd_moment_arm_m(int joint, double q_rad);
/** Exact force-sensor gain g(q) = F_sensor / F_rod of the model's joint (paper §IV-A L2/L3):
 *  1 for an in-line rod load cell; u(q) . n(q) for a load pin (u: unit vector from the base
 *  pin to the rod-end pin, n: the pin's sensitive axis, fixed in the parent or child link). */
double hyd_sensor_gain(int joint, double q_rad);
/** Same for an arbitrary parameter set (the instance's geometry). */
double hyd_params_sensor_gain(const hyd_params_t *p, double q_rad);
double hyd_params_rod_length_m(const hyd_params_t *p, double q_rad);
double hyd_params_moment_arm_m(const hyd_params_t *p, double q_rad);

/** Hydraulic stiffness of the blocked cylinder at rod length L (N/m):
 *  beta (A_a^2 / V_a + A_b^2 / V_b). Times moment_arm^2: joint-space stiffness. */
double hyd_stiffness_N_m(const hyd_params_t *p, double rod_length_m);

/** Piston + rod mass reflected to the joint, m_p r(q)^2 (kg m^2): not applied by hyd_step
 *  (an emulator may add it to the child link's inertia about the axis). */
double hyd_reflected_inertia_kgm2(const hyd_params_t *p, double q_rad);

#endif /* HYD_H */
