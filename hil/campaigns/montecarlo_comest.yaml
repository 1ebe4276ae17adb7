# issue 26: the Monte Carlo of montecarlo.yaml (same robots, ranges, push, seed, 300 runs) with
# the online CoM offset / mass estimator on (base push_back_comest = push_back + com_estimator).
# Monte Carlo over model error (issue 12, docs/robustness.md): 300 robots that differ from the
# firmware's model, each pushed backward at the chest with 80 % of the nominal survivable
# impulse (fragility_quick: survived 32, fell from 36 N·s at 180° -> 34 N·s nominal; 80 % =
# 27.2 N·s). About 30 min with 2 workers on the idle 2-core machine.
name: montecarlo_comest
description: >-
  Survival of a 27.2 N·s backward chest push (80 % of the nominal threshold) over model error
  the controller is not told about: mass ±5 %, CoM offset ±2 cm, link inertias ±20 %, valve
  bandwidth ±30 %, supply 17-21 MPa, friction 0.5-1.0, sensor noise x1-3, gyro bias.
kind: montecarlo
scenario: push_back_comest
duration_s: 5.0
n_runs: 300
seed: 12
push: {link: chest, point_m: [0.0, 0.0, 0.25], direction_deg: 180, duration_s: 0.3,
       impulse_N_s: 27.2, t_s: 1.5}
# settled = back within 2 cm of where the true CoM rested before the push: with an unknown CoM
# offset the true CoM rests off the target by that offset, by design (docs/scenarios.md)
pass: {no_fall: true, com_settle_m: 0.02, com_settle_s: 3.0, com_settle_ref: rest}
# push_back only damps the CoM height (K_PC,z = 0, as in the paper's Fig. 10). Then any unknown
# extra mass makes the robot sink: +4.7 % mass squats the pelvis by 12 cm in 2 s and the true
# CoM never settles (measured, docs/robustness.md). Hold the height as `interactive` does, so
# this campaign measures the balance, not the squat.
gains: {kp_com_z_N_m: 5000.0}
# sensor noise (standard deviations) at scale 1: a MEMS IMU of CB's class and the load cells'
# electrical noise; noise_scale multiplies all three
nominal_noise: {gyro_noise_rad_s: 0.0017, acc_noise_m_s2: 0.02, load_cell_noise_N: 5.0}
parameters:
  mass_scale: {uniform: [0.95, 1.05]}
  com_offset_x_m: {uniform: [-0.02, 0.02]}
  com_offset_y_m: {uniform: [-0.02, 0.02]}
  inertia_scale: {uniform: [0.8, 1.2]}
  valve_bandwidth_scale: {uniform: [0.7, 1.3]}
  supply_MPa: {uniform: [17.0, 21.0]}
  mu: {uniform: [0.5, 1.0]}
  noise_scale: {uniform: [1.0, 3.0]}
  gyro_bias_x_rad_s: {uniform: [-0.005, 0.005]}
  gyro_bias_y_rad_s: {uniform: [-0.005, 0.005]}
