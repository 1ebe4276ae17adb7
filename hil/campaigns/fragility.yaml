# Push fragility map (issue 12): 16 directions x 3 push points x 2 durations, each by
# bisection to ±1 N·s on the emulator's truth: 96 cases x 5 runs = 480 runs (33 min with 2
# workers on the 2-core machine; more workers or SCHEDULER=tcp://... scale it out).
name: fragility
description: >-
  Largest survivable push per direction at the pelvis, chest and shoulder height, for 0.1 s
  and 0.3 s half-sine pushes; push_back stance and gains; survived = no fall and the true CoM
  back within 2 cm of its target within 3.5 s.
kind: fragility
scenario: push_back
duration_s: 6.0
fragility:
  t_s: 1.5
  directions_deg: [0, 22.5, 45, 67.5, 90, 112.5, 135, 157.5, 180, 202.5, 225, 247.5, 270, 292.5, 315, 337.5]
  points:
    pelvis: {link: pelvis, point_m: [0.0, 0.0, 0.0]}
    chest: {link: chest, point_m: [0.0, 0.0, 0.25]}
    shoulder: {link: chest, point_m: [0.0, 0.0, 0.36]}
  durations_s: [0.1, 0.3]
  lo_N_s: 0.0
  hi_N_s: 64.0
  tol_N_s: 2.0
  com_height_m: 0.85
  pass: {no_fall: true, com_settle_m: 0.02, com_settle_s: 3.5}
