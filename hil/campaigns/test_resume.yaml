# Four very short runs (a 2 x 2 gain grid), used by tests/hil/test_campaign.py to check the
# engine: Dask LocalCluster, isolated runs, kill and resume.
name: test_resume
description: engine test (4 short runs)
kind: grid
scenario: push_back
duration_s: 1.0
pass: {no_fall: true}
grid:
  kp_com_xy_N_m: [300, 400]
  kd_com_xy_N_s_m: [250, 300]
