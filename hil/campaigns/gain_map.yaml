# Gain map (issue 12, answers issue 10 item 5 with data): survival and settling of
# push_back's first push (23 N·s) over the horizontal (K_PC, K_DC) plane, including the
# paper's (100, 50) and our (400, 300). 30 runs (~8 min with 2 workers).
name: gain_map
description: >-
  push_back's first push (120 N half-sine, 0.3 s, 23 N·s) over horizontal CoM gains (29);
  verdict on truth (no fall, CoM back within 1 cm in 3 s).
kind: grid
scenario: push_back
duration_s: 6.0
pass: {no_fall: true, com_settle_m: 0.01, com_settle_s: 3.0}
grid:
  kp_com_xy_N_m: [100, 200, 400, 700, 1000]
  kd_com_xy_N_s_m: [50, 100, 150, 200, 300, 500]
