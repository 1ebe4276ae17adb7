/**
 * @file sim_faults.h
 * @brief The emulator's part of a scenario's fault plan (issue 11, docs/faults.md
 *        "Injection"): sensor faults on the lockstep wiring, hydraulic faults in the actuator
 *        model. The truth record keeps the true values; only the wiring (what the firmware
 *        sees) is faulted.
 *
 * Per tick k (t_us = k * CB_JOINT_PERIOD_US), after cbsim wrote the true sensor sample into
 * the wiring:   sim_faults_sensors(&sf, t_us, k, shm->joint, shm->gyro_rad_s, shm->accel_m_s2);
 * and before the physics step:  sim_faults_hydraulics(&sf, t_us, &sim).
 *
 * Sensor kinds (targets: joint, or axis for gyro_bias):
 *  - encoder_stuck: the counts frozen at their value on the first tick of the window;
 *  - encoder_spike: on `rate` of the ticks, +-amp_deg (random sign) for that tick only;
 *  - loadcell_saturate (clip at +-limit_N), loadcell_offset (+offset_N), loadcell_nan (NaN);
 *  - gyro_bias: bias_deg_s added to one axis (a step at t_s);
 *  - imu_dropout: gyro and accelerometer frozen at the last sample before t_s (nan = 0) or
 *    NaN (nan = 1);
 *  - accel_saturate: every accelerometer axis clipped at +-limit_m_s2.
 * Hydraulic kinds (valve mode only; CB_ERR_STATE in torque mode):
 *  - supply_drop: supply 21 MPa -> to_MPa, linearly over ramp_s (0: a step) from t_s, back
 *    to nominal at t_s + dur_s (dur_s 0: never);
 *  - valve_null_shift: shift_frac of the rated current added to the valve command;
 *  - valve_stuck: the spool frozen where it is at t_s;
 *  - leakage: the valve's internal leakage (P -> T across the lands, the model's only leakage
 *    path) times leak_scale.
 * Draws (encoder_spike) are cb_fault_rand(fault, tick): the same every run.
 */
#ifndef SIM_FAULTS_H
#define SIM_FAULTS_H

#include <stdint.h>

#include "cbsim.h"
#include "port/hil/cb_fault_plan.h"
#include "port/hil/cb_lockstep.h"

typedef struct {
    cb_fault_plan_t plan;
    int has_sensor, has_hyd;
    /* encoder_stuck: held counts per fault; imu_dropout (frozen): held IMU sample */
    uint8_t held[CB_FAULT_MAX];
    int32_t held_counts[CB_FAULT_MAX];
    double held_gyro[CB_FAULT_MAX][3], held_acc[CB_FAULT_MAX][3];
    double last_gyro[3], last_acc[3]; /* previous tick's (faulted) IMU sample */
    int have_last;
    /* hydraulics: what is applied now (changes only when a fault starts or ends) */
    double nominal_supply_Pa, supply_Pa;
    cbsim_valve_fault_t valve[CB_N_JOINTS];
    uint64_t injected[CB_FAULT_N_KINDS]; /**< samples (sensor) or ticks (hydraulic) affected */
} sim_faults_t;

/** Keeps the plan's sensor and hydraulic faults (the plan is copied). */
void sim_faults_init(sim_faults_t *sf, const cb_fault_plan_t *plan);

/** Applies the sensor faults active at t_us to one wiring sample, in place. */
void sim_faults_sensors(sim_faults_t *sf, int64_t t_us, uint64_t tick,
                        cb_wire_joint_sensor_t joint[CB_N_JOINTS], double gyro_rad_s[3],
                        double accel_m_s2[3]);

/** Sets the hydraulic faults active at t_us in the emulator (only calls it when something
 *  changes, so a plan without hydraulic faults never touches the model). */
cb_status_t sim_faults_hydraulics(sim_faults_t *sf, int64_t t_us, cbsim_t *sim);

/** Supply pressure scripted for t_us (Pa), from the nominal one. */
double sim_faults_supply_Pa(const sim_faults_t *sf, int64_t t_us, double nominal_Pa);

/** Prints `cbsim: sim_faults {"encoder_stuck": 1234, ...}` (non-zero counts) to f. */
void sim_faults_print(const sim_faults_t *sf, void *file);

#endif /* SIM_FAULTS_H */
