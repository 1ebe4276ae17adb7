/**
 * @file cbsim.h
 * @brief CB emulator (`cbsim`): ODE 0.16 rigid-body world of the CB robot built from the
 *        generated model tables (build/gen/cb_model.h), ground contact, sensors sampled at the
 *        physics rate, scripted pushes, spring-damper "hands", ground truth.
 *
 * The emulator is the time master: one call to cbsim_step() advances the world by exactly one
 * physics step, CB_JOINT_PERIOD_US (0.2 ms, 5 kHz, firmware/common/cb_config.h). Runs are
 * deterministic (single thread, ODE's global RNG seeded and saved/restored per instance, own
 * seeded noise generator): the same config and the same actuation sequence give bitwise
 * identical sensors and truth.
 *
 * Host code: cbsim_init() allocates (ODE world, bodies, one private block); cbsim_step() does
 * not allocate in cbsim itself (ODE reuses its step arena). Units are SI; frames: `_w` world
 * (z up, gravity along -z), `_b` base (pelvis link frame), `_l` a link frame.
 *
 * Calling rules: cbsim_config_default() -> edit -> cbsim_init() -> cbsim_step() every tick ->
 * cbsim_destroy(). Several instances may live in one process (not used from two threads).
 */
#ifndef CBSIM_H
#define CBSIM_H

#include <stdint.h>

#include "cb_config.h"
#include "cb_model.h"
#include "cb_status.h"

#define CBSIM_MAX_PUSHES 16
#define CBSIM_MAX_HANDS 4
/** Ground-truth records of individual ODE contacts per step (surplus contacts still act,
 *  they are only not listed). */
#define CBSIM_MAX_CONTACT_REC 48

/** How the robot is held. */
typedef enum {
    CBSIM_MOUNT_STANDING = 0, /**< free-floating base, soles resting on the ground */
    CBSIM_MOUNT_HUNG = 1,     /**< pelvis fixed in the world (fixed joint), feet clear */
} cbsim_mount_t;

/** How actuation enters the world (one choice per run). */
typedef enum {
    CBSIM_ACT_TORQUE = 0, /**< ideal joint torque tau_Nm[] */
    CBSIM_ACT_VALVE = 1,  /**< servo-valve currents through the cbhyd actuator model */
} cbsim_act_mode_t;

/** Sole collision geometry. */
typedef enum {
    CBSIM_SOLE_BOX = 0,     /**< the sole box of cb_soles[] (box-plane / box-box contacts) */
    CBSIM_SOLE_SPHERES = 1, /**< 4 small spheres at the preset corners cb_contacts[] */
} cbsim_sole_geom_t;

typedef enum {
    CBSIM_STEPPER_QUICK = 0, /**< dWorldQuickStep (PGS/SOR, O(rows * iterations)) */
    CBSIM_STEPPER_DIRECT = 1 /**< dWorldStep (Dantzig LCP, O(rows^3); reference only) */
} cbsim_stepper_kind_t;

typedef enum {
    CBSIM_PROFILE_STEP = 0,     /**< constant force for the duration */
    CBSIM_PROFILE_HALF_SINE = 1 /**< F * sin(pi (t - t0) / T) for t in [t0, t0 + T] */
} cbsim_push_profile_t;

/** Which physics engine runs the world (docs/cross_sim.md). Both build the same robot from
 *  the same model, apply the same hydraulics, sensors, noise, pushes and hands, and report
 *  the same truth; only the rigid-body dynamics and the contact model differ. */
typedef enum {
    CBSIM_ENGINE_ODE = 0,    /**< ODE 0.16, hil/sim/cbsim.c (the default) */
    CBSIM_ENGINE_MUJOCO = 1, /**< MuJoCo 4.0 (pinned wheel mujoco-core), hil/sim/cbsim_mj.c */
} cbsim_engine_t;

/** MuJoCo settings (CBSIM_ENGINE_MUJOCO; the ODE stepper settings are not read then). By
 *  default each sole contact is cbsim_contact_cfg_t's corner spring k, damper c in N/m and
 *  N s/m, like ODE's: a direct solref scaled by the sole body's invweight, so the standing
 *  robot sinks ODE's g M / (8 k) for any impedance d; d (solimp d0 = dmax) weights MuJoCo's
 *  rigid, acceleration-level part of the contact force, 0.1 by default (docs/cross_sim.md
 *  "Contact", tests/sim/test_sim_mujoco.c). */
typedef struct {
    int iterations;           /**< Newton solver iterations (max) */
    double tolerance;         /**< solver tolerance */
    int elliptic;             /**< 1: elliptic friction cones, 0: pyramidal */
    double impedance;         /**< solimp d (0.1 .. 0.9999); low: the spring's force, high: rigid */
    double limit_timeconst_s; /**< joint-limit solref time constant (damping ratio 1) */
    int integrator; /**< 0 semi-implicit Euler, 1 implicitfast, 2 implicit (Coriolis too) */
    /** CBSIM_MJ_CONTACT_SPRING (default): each contact is cbsim_contact_cfg_t's corner spring
     *  k, damper c in N/m, N s/m (direct solref scaled by the sole body's invweight, so that
     *  MuJoCo's quasi-static force is k depth + c rate), impedance d only adds the rigid part;
     *  CBSIM_MJ_CONTACT_TIMECONST: solref (timeconst, dampratio) from k, c on M/8 (session 5). */
    int contact_model;
    int ground_mix;  /**< 1: the terrain geoms' MJCF solref/solimp are mixed in (session 5 runs) */
    double impratio; /**< friction-to-normal impedance ratio (MuJoCo opt.impratio, 1) */
    int noslip_iterations; /**< MuJoCo's post-solve no-slip iterations (0: off) */
} cbsim_mujoco_cfg_t;

enum { CBSIM_MJ_CONTACT_SPRING = 0, CBSIM_MJ_CONTACT_TIMECONST = 1 };

/** ODE stepper settings. */
typedef struct {
    cbsim_stepper_kind_t kind;
    int iterations;    /**< QuickStep iterations */
    double sor_w;      /**< QuickStep over-relaxation */
    double global_cfm; /**< world CFM (joints) */
    double global_erp; /**< world ERP (joint drift correction) */
} cbsim_stepper_cfg_t;

/** Soft contact: per-contact-point spring k and damper c, converted to ERP/CFM with the
 *  physics step h: ERP = h k / (h k + c), CFM = 1 / (h k + c) (ODE manual, "Soft constraint
 *  and constraint force mixing"). A body resting on n points sinks by m g / (n k). */
typedef struct {
    double stiffness_N_m;
    double damping_N_s_m;
    double mu; /**< Coulomb friction (pyramid, dContactApprox1: scaled by the normal force) */
    cbsim_sole_geom_t sole_geom;
    double sphere_radius_m;    /**< CBSIM_SOLE_SPHERES only */
    int max_contacts_per_pair; /**< cap on dCollide output per geom pair */
    int body_collision;        /**< 1: coarse capsules on the other links also hit the ground */
} cbsim_contact_cfg_t;

/** Terrain: a plane through the origin sloping up along +x (rotation about world y), and an
 *  optional static box (a block or step) on it. */
typedef struct {
    double slope_rad; /**< ground height z = x tan(slope) */
    int block_enabled;
    double block_center_w[3]; /**< centre of the block box (m) */
    double block_size_m[3];   /**< full edge lengths x, y, z (m) */
    double block_yaw_rad;
} cbsim_ground_cfg_t;

/** Sensor model. Encoders quantise the true angle to 2^bits counts per revolution (rounding).
 *  Noise is Gaussian (std), biases are added constants; all draws come from a generator
 *  seeded with cbsim_config_t.seed. A resolution of 0 means no quantisation. */
typedef struct {
    int encoder_bits;
    double gyro_noise_rad_s;
    double gyro_bias_rad_s[3];
    double gyro_resolution_rad_s;
    double acc_noise_m_s2;
    double acc_bias_m_s2[3];
    double acc_resolution_m_s2;
    double load_cell_noise_N;
    double pressure_noise_Pa;
} cbsim_sensor_cfg_t;

/** A scripted external push on a link: force_w (world frame, N) applied at point_l (link
 *  frame, m) from t_start_s for duration_s, with the given profile. */
typedef struct {
    int link;
    double point_l[3];
    double force_w[3];
    double t_start_s;
    double duration_s;
    cbsim_push_profile_t profile;
} cbsim_push_t;

/** A spring-damper "hand" pulling point_l of link toward a moving target:
 *  target(t) = center + velocity (t - t0) + amplitude sin(2 pi freq (t - t0) + phase),
 *  with center = the point's initial world position when center_is_relative, else center_w.
 *  F = k (target - p) + c (dtarget - dp), clipped to max_force_N (0 = no clip). Active for
 *  t in [t_start_s, t_stop_s). */
typedef struct {
    int link;
    double point_l[3];
    int center_is_relative;
    double center_w[3];
    double velocity_w[3];
    double amplitude_w[3];
    double freq_hz;
    double phase_rad;
    double stiffness_N_m;
    double damping_N_s_m;
    double max_force_N;
    double t_start_s;
    double t_stop_s;
    /** 1: a pushing hand (issue 14): the centre is the point's position at t_start_s, and the
     *  hand only presses: the force is its component along the unit vector of amplitude_w (+
     *  velocity_w), kept only while >= 0 (a palm on the surface, never pulling) */
    int push_only;
} cbsim_hand_t;

/** Model error (issue 12, Monte Carlo campaigns): how the emulated robot differs from the
 *  model the firmware was given (the cb_model tables). The controller is not told. The
 *  identity (cbsim_config_default) is the nominal robot. */
typedef struct {
    double mass_scale;            /**< every link mass and inertia x this */
    double inertia_scale;         /**< every link inertia x this (on top of mass_scale) */
    double com_offset_m[3];       /**< every link's CoM moved by this, in its link frame: the
                                       whole-body CoM moves by it at the zero posture */
    double valve_bandwidth_scale; /**< servo-valve spool bandwidth x this */
    double supply_Pa;             /**< hydraulic supply pressure (0: the model's CB_SUPPLY_PA) */
} cbsim_model_error_t;

typedef struct {
    cbsim_mount_t mount;
    cbsim_act_mode_t actuation;
    double q0_rad[CB_N_JOINTS]; /**< initial posture (joint order of cb_joints[]) */
    double base_xy_w[2];        /**< pelvis position in the ground plane */
    double hang_clearance_m;    /**< HUNG: lowest sole point this far above the terrain */
    double drop_height_m;       /**< STANDING: start this far above resting (drop tests) */
    int adapt_ankles_to_slope;  /**< add -slope to both ankle_flex of q0 (feet flat) */
    int joint_limits;           /**< 1: hinge stops at the URDF limits */
    double limit_stiffness_Nm_rad;
    double limit_damping_Nm_s_rad;
    cbsim_ground_cfg_t ground;
    cbsim_contact_cfg_t contact;
    cbsim_stepper_cfg_t stepper;
    cbsim_sensor_cfg_t sensors;
    uint64_t seed;
    int n_pushes;
    cbsim_push_t pushes[CBSIM_MAX_PUSHES];
    int n_hands;
    cbsim_hand_t hands[CBSIM_MAX_HANDS];
    double fall_pelvis_height_m; /**< fallen when the pelvis is lower above the terrain */
    int profile;                 /**< 1: measure time per phase (cbsim_get_profile) */
    cbsim_model_error_t model_error;
    cbsim_engine_t engine;     /**< CBSIM_ENGINE_ODE unless set */
    cbsim_mujoco_cfg_t mujoco; /**< CBSIM_ENGINE_MUJOCO only */
} cbsim_config_t;

/** Actuation for one step; only the array of the configured mode is read. */
typedef struct {
    double tau_Nm[CB_N_JOINTS];          /**< CBSIM_ACT_TORQUE */
    double valve_current_A[CB_N_JOINTS]; /**< CBSIM_ACT_VALVE */
} cbsim_actuation_t;

/* The output structs below have no padding (checked in cbsim.c), so two runs can be compared
 * byte for byte. */

/** What the firmware sees, sampled at the end of each step (5 kHz). */
typedef struct {
    int64_t t_us;
    double q_rad[CB_N_JOINTS]; /**< encoder angle, quantised */
    /** joint force-sensor reading (N, + with the rod extending): the in-line rod load cell,
     *  or on the leg pitch joints the base load pin, reading rod force * g(q) (cb_model.h
     *  CB_SENSOR_*, docs/joint.md). Valve mode: from cbhyd. Torque mode: tau / (dL/dq) g(q)
     *  when cbhyd's geometry is linked in, else 0. */
    double rod_force_N[CB_N_JOINTS];
    int32_t rod_force_valid;    /**< 0 when rod_force_N is not modelled in this build/mode */
    int32_t pressures_valid;    /**< 0 in torque mode */
    double p_a_Pa[CB_N_JOINTS]; /**< chamber pressures (valve mode; 0 in torque mode) */
    double p_b_Pa[CB_N_JOINTS];
    double gyro_b[3]; /**< pelvis angular velocity, base frame (rad/s) */
    double acc_b[3];  /**< specific force at the IMU point, base frame (m/s^2; +g up at rest) */
} cbsim_sensors_t;

/** One ODE contact of the last step, as applied. */
typedef struct {
    int32_t link;       /**< robot link */
    int32_t sole;       /**< 0/1 when the geom is a sole, else -1 */
    int32_t corner;     /**< nearest preset contact point (cb_contacts index) or -1 */
    int32_t terrain;    /**< 0 ground plane, 1 block */
    double pos_w[3];    /**< contact point */
    double normal_w[3]; /**< ground normal (pointing into the robot) */
    double depth_m;
    double force_w[3]; /**< force on the robot */
} cbsim_contact_rec_t;

typedef struct {
    int64_t t_us;
    double t_s;
    /* base (pelvis link frame) */
    double base_pos_w[3];
    double base_quat_w[4]; /**< w, x, y, z */
    double base_R_w[9];    /**< row-major rotation, base -> world */
    double base_vel_w[3];  /**< velocity of the pelvis frame origin */
    double base_omega_w[3];
    double base_omega_b[3];
    /* joints */
    double q_rad[CB_N_JOINTS];
    double dq_rad_s[CB_N_JOINTS];
    double tau_Nm[CB_N_JOINTS]; /**< joint torque applied this step */
    /* whole body */
    double com_w[3];
    double com_vel_w[3];
    double energy_kin_J;
    double energy_pot_J; /**< m g z, z = 0 at the world origin */
    /* contact */
    double sole_force_w[CB_N_SOLES][3]; /**< total ground force on each sole */
    double sole_cop_w[CB_N_SOLES][3];   /**< CoP of each sole (valid when its fz > 0) */
    int32_t sole_in_contact[CB_N_SOLES];
    double cop_w[3]; /**< total CoP (normal-force weighted contact points) */
    double total_contact_force_w[3];
    double corner_normal_force_N[CB_N_CONTACTS]; /**< per preset sole corner */
    double corner_pos_w[CB_N_CONTACTS][3];       /**< preset sole corners (where they are) */
    double sole_center_w[CB_N_SOLES][3]; /**< centre of each sole's bottom face (Σ_W origin) */
    double sole_x_w[CB_N_SOLES][3];      /**< each sole's forward axis (Σ_W heading) */
    int32_t n_contacts;                  /**< ODE contacts this step (all) */
    int32_t n_contact_rec;               /**< listed in contacts[] */
    cbsim_contact_rec_t contacts[CBSIM_MAX_CONTACT_REC];
    double hanger_force_w[3]; /**< HUNG: force of the fixture on the pelvis */
    double hanger_torque_w[3];
    /* external forces */
    double push_force_w[CBSIM_MAX_PUSHES][3];
    double push_point_w[CBSIM_MAX_PUSHES][3];
    double hand_force_w[CBSIM_MAX_HANDS][3];
    double hand_point_w[CBSIM_MAX_HANDS][3];
    double hand_target_w[CBSIM_MAX_HANDS][3];
    double ext_force_w[3]; /**< sum of push and hand forces */
    /* 6-axis force/torque sensor of each foot (issue 14): what a sole-mounted F/T sensor
     * reads, the ground-contact wrench on the sole, force and moment about the sole's bottom
     * centre, both in the foot-link frame (the emulator's truth stands in for the sensor) */
    double sole_ft_force_s_N[CB_N_SOLES][3];
    double sole_ft_moment_s_Nm[CB_N_SOLES][3];
    /* hydraulics (valve mode; 0 otherwise): flow each actuator draws from the supply and the
     * total supply power sum(supply pressure * supply flow) */
    double supply_flow_m3_s[CB_N_JOINTS];
    double hyd_power_W;
    /* joint constraint health */
    double max_joint_error_m; /**< max anchor separation over all hinges */
    /* fall detector (latched) */
    int32_t fallen;
    int32_t fall_reason; /**< 1 pelvis low, 2 non-sole body touched the terrain */
    int32_t fall_link;   /**< link that touched, reason 2 (else -1) */
    int32_t mount;       /**< cbsim_mount_t of this run */
    double fall_t_s;
} cbsim_truth_t;

/** Cumulative wall time per phase since init (when config.profile = 1). */
typedef struct {
    int64_t steps;
    double collision_s;
    double ode_step_s;
    double hydraulics_s;
    double other_s; /**< forces, sensors, truth */
} cbsim_profile_t;

struct cbsim_priv;
struct cbsim_mj;
typedef struct {
    struct cbsim_priv *p; /**< ODE world (CBSIM_ENGINE_ODE) */
    struct cbsim_mj *mj;  /**< MuJoCo world (CBSIM_ENGINE_MUJOCO) */
} cbsim_t;

/** Defaults: standing, ideal torque, q0 = slightly bent knees (hip_flex -0.25, knee 0.5,
 *  ankle_flex -0.25 rad), flat ground, recommended stepper/contact settings
 *  (docs/emulator.md), no pushes, no noise but 17-bit encoders. */
void cbsim_config_default(cbsim_config_t *cfg);

/** Validates cfg and builds the world. CB_ERR_ARG on NULL or bad indices/values,
 *  CB_ERR_UNSUPPORTED for valve mode in a build without cbhyd. */
cb_status_t cbsim_init(cbsim_t *sim, const cbsim_config_t *cfg);

/** One physics step (CB_JOINT_PERIOD_US): applies `in`, pushes and hands, collides, steps ODE,
 *  then samples sensors and truth at the new time. sens / truth may be NULL.
 *  CB_ERR_NAN on a non-finite input (nothing is stepped) or a non-finite state after the step. */
cb_status_t cbsim_step(cbsim_t *sim, const cbsim_actuation_t *in, cbsim_sensors_t *sens,
                       cbsim_truth_t *truth);

/** Sensors and truth of the current state (after init: time 0, no contact forces yet: they
 *  are those of the last step) without stepping. */
cb_status_t cbsim_observe(const cbsim_t *sim, cbsim_sensors_t *sens, cbsim_truth_t *truth);

cb_status_t cbsim_get_profile(const cbsim_t *sim, cbsim_profile_t *prof);

/** Adds a push while running (live CB_PUSH). Acts from max(push->t_start_s, now) for
 *  duration_s; fills a free slot of cfg.pushes or reuses one whose push is over. The slot
 *  index goes to *slot (may be NULL). CB_ERR_ARG for a bad link/value/profile or a duration
 *  <= 0, CB_ERR_RANGE when all CBSIM_MAX_PUSHES slots are still active. Nothing changes on
 *  error. Scripted runs without live pushes never call it (determinism unchanged). */
cb_status_t cbsim_add_push(cbsim_t *sim, const cbsim_push_t *push, int *slot);

/** Releases everything; safe on a zeroed or already destroyed object. */
void cbsim_destroy(cbsim_t *sim);

/** Soft-contact conversion used for every contact and hinge stop (see cbsim_contact_cfg_t). */
void cbsim_soft_erp_cfm(double k, double c, double h_s, double *erp, double *cfm);

/** 1 when this build links the cbhyd hydraulic actuator model (valve mode available). */
int cbsim_has_hydraulics(void);

/** Hydraulic faults of one actuator (issue 11, docs/faults.md "Injection"). */
typedef struct {
    double null_shift_frac; /**< valve null shift: fraction of the rated current added */
    int spool_stuck;        /**< 1: the spool stays where it is */
    double leak_scale;      /**< valve internal leakage x this (1: nominal) */
} cbsim_valve_fault_t;

/** Supply pressure of every actuator from the next step on (Pa, absolute; valve mode).
 *  CB_ERR_STATE in torque mode, CB_ERR_ARG for a non-finite value. Runs without hydraulic
 *  faults never call it. */
cb_status_t cbsim_set_supply_Pa(cbsim_t *sim, double supply_Pa);
/** The supply pressure in effect (Pa); 0 in torque mode (no hydraulics). */
double cbsim_supply_Pa(const cbsim_t *sim);
/** Valve faults of actuator `joint` from the next step on (valve mode); NULL clears them. */
cb_status_t cbsim_set_valve_fault(cbsim_t *sim, int joint, const cbsim_valve_fault_t *f);

#endif /* CBSIM_H */
