# Issue 14, experiment 2: largest survivable chest push (0.3 s half-sine) backward, forward
# and sideways, by bisection on the emulator's truth. tools/hil/compare.py runs it once per
# controller with overrides: {controller: compliant | position} (make compare).
name: compare_impulse
description: >-
  Largest survivable chest push (0.3 s half-sine) in 3 directions; survived = no fall and the
  true CoM back within 2 cm of its target within 3 s.
kind: fragility
scenario: compare_stand
duration_s: 5.0
fragility:
  t_s: 1.5
  directions_deg: [180, 0, 90]
  points:
    chest: {link: chest, point_m: [0.0, 0.0, 0.25]}
  durations_s: [0.3]
  lo_N_s: 0.0
  hi_N_s: 64.0
  tol_N_s: 2.0
  com_height_m: 0.85
  pass: {no_fall: true, com_settle_m: 0.02, com_settle_s: 3.0}
