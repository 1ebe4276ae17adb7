# Both emulator engines as a grid axis (docs/cross_sim.md): push_back's two pushes scaled,
# on ODE and on MuJoCo. `make campaign CAMPAIGN=hil/campaigns/cross_sim_grid.yaml` (~16 runs).
name: cross_sim_grid
description: >-
  push_back (short, 6 s) with its first push scaled 1.0 .. 2.5 on both physics engines; the
  verdict is the scenario's, on the emulator's truth.
kind: grid
scenario: push_back
duration_s: 6.0
grid:
  sim: [ode, mujoco]
  push_scale: [1.0, 1.5, 2.0, 2.5]
