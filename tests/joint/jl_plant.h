/**
 * @file jl_plant.h
 * @brief Test rig for the joint image: one joint controller (jctl, float) driving the
 *        emulator's actuator model (cbhyd, double) on a 1-DoF rigid joint, coupled exactly as
 *        the emulator does it (sensors of tick k -> jctl_step -> hyd_step over [k, k+1] ->
 *        semi-implicit Euler of the joint inertia). Sensors: 17-bit encoder, the joint's force
 *        sensor (rod load cell, or load pin reading rod force * g(q): hyd_output_t
 *        .sensor_force_N, as the emulator wires it), chamber pressures.
 */
#ifndef JL_PLANT_H
#define JL_PLANT_H

#include <stdint.h>

#include "hyd.h"
#include "jctl.h"

typedef struct {
    int joint;
    jctl_t ctl;
    hyd_actuator_t hyd;
    hyd_output_t ho;  /**< last actuator output (state at the current tick) */
    jctl_output_t jo; /**< last controller output */
    double inertia_kgm2;
    double q, dq; /**< joint state */
    int blocked;  /**< 1: q held fixed (dq = 0) */
    /* environment torque: k_env (q_anchor - q) - c_env dq */
    double k_env, c_env, q_anchor;
    int64_t t_us;
    int use_pressure_sensors;
    jctl_command_t cmd;
} jl_plant_t;

/** Rigid subtree inertia about joint k's axis in the zero posture (kg m^2), from cb_model. */
double jl_subtree_inertia(int joint);

/** Controller defaults (cfg NULL), hydraulics defaults, joint at q0 at rest. */
int jl_init(jl_plant_t *pl, int joint, double q0, double inertia_kgm2, const jctl_config_t *cfg);
/** Set the command (stamped with the current time: a fresh command). */
void jl_command(jl_plant_t *pl, jctl_mode_t mode, double tau, double q_des, double dq_des);
/** One 5 kHz tick. Returns the jctl_step status. */
int jl_tick(jl_plant_t *pl);

#endif /* JL_PLANT_H */
