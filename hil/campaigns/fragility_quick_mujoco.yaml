# The quick fragility map (fragility_quick.yaml) on the MuJoCo engine (docs/cross_sim.md):
# Same 8 directions, same bisection, same verdict; only the physics engine differs.
name: fragility_quick_mujoco
description: >-
  Largest survivable chest push (0.3 s half-sine) in 8 horizontal directions, push_back stance
  and gains; survived = no fall and the true CoM back within 2 cm of its target within 3.5 s.
kind: fragility
overrides: {sim: mujoco}
scenario: push_back
duration_s: 6.0
fragility:
  t_s: 1.5
  directions_deg: [0, 45, 90, 135, 180, 225, 270, 315]
  points:
    chest: {link: chest, point_m: [0.0, 0.0, 0.25]}
  durations_s: [0.3]
  lo_N_s: 0.0
  hi_N_s: 64.0
  tol_N_s: 4.0
  com_height_m: 0.85
  pass: {no_fall: true, com_settle_m: 0.02, com_settle_s: 3.5}
