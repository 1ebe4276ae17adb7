# issue 26: fragility_quick.yaml with the CoM offset / mass estimator on (base push_back_comest).
# `make sweep` = `make campaign CAMPAIGN=hil/campaigns/fragility_quick.yaml` (~7 min on the
# 2-core machine): the largest chest push (0.3 s half-sine) survived in 8 directions, by
# bisection to ±2 N·s on the emulator's truth. The full map is fragility.yaml.
name: fragility_quick_comest
description: >-
  Largest survivable chest push (0.3 s half-sine) in 8 horizontal directions, push_back stance
  and gains; survived = no fall and the true CoM back within 2 cm of its target within 3.5 s.
kind: fragility
scenario: push_back_comest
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
