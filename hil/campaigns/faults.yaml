# Fault campaign (issue 11, `make faults`, docs/faults.md): every fault kind of
# firmware/port/hil/cb_fault_plan.h at 2-3 severities against push_back's first push (120 N
# chest push at 2.0 s), faults from 1.5 s to the end of the 6 s run unless dur_s says otherwise.
# Outcome from the emulator's truth (tools/hil/faults.py). `target` lists the acceptable
# outcomes where issue 11 sets one (or where a robot that does less would be a defect).
# `bus: all` expands to one fault per CAN bus.
name: faults
description: >-
  Every fault kind at 2-3 severities against push_back (first push), outcome judged on the
  emulator's truth.
kind: faults
scenario: push_back
duration_s: 6.0
fault_t_s: 1.5
pass: {no_fall: true, com_settle_m: 0.01, com_settle_s: 3.0}
cases:
  # ---- CAN ------------------------------------------------------------------------------
  - {name: can_loss_10pct, faults: [{kind: can_loss, bus: all, rate: 0.10}],
     target: [balanced, degraded but up]}
  - {name: can_loss_30pct_bursts, faults: [{kind: can_loss, bus: all, rate: 0.30, burst: 5}]}
  - {name: can_loss_r_leg_bursts, faults: [{kind: can_loss, bus: r_leg, rate: 0.05, burst: 20}]}
  - {name: can_corrupt_payload, faults: [{kind: can_corrupt, bus: all, rate: 0.05, crc: 0}],
     target: [balanced, degraded but up]}
  - {name: can_corrupt_crc, faults: [{kind: can_corrupt, bus: all, rate: 0.20, crc: 1}]}
  - {name: can_duplicate_20pct, faults: [{kind: can_duplicate, bus: all, rate: 0.20}],
     target: [balanced, degraded but up]}
  - {name: can_duplicate_all, faults: [{kind: can_duplicate, bus: all, rate: 1.0}]}
  - {name: can_reorder_20pct, faults: [{kind: can_reorder, bus: all, rate: 0.20}],
     target: [balanced, degraded but up]}
  - {name: can_reorder_50pct, faults: [{kind: can_reorder, bus: all, rate: 0.50}]}
  - {name: can_delay_1ms, faults: [{kind: can_delay, bus: all, delay_ms: 1, jitter_ms: 0.5}],
     target: [balanced, degraded but up]}
  - {name: can_delay_4ms, faults: [{kind: can_delay, bus: all, delay_ms: 4, jitter_ms: 2}]}
  - {name: board_silent_arm, faults: [{kind: board_silent, joint: r_elbow}],
     target: [balanced, degraded but up]}
  - {name: board_silent_leg, faults: [{kind: board_silent, joint: l_knee}],
     target: [controlled descent, degraded but up, balanced]}
  - {name: board_babble_arm, faults: [{kind: board_babble, joint: r_wrist_flex, rate_hz: 2000}]}
  - {name: board_babble_leg_flood, faults: [{kind: board_babble, joint: r_ankle_abd, rate_hz: 20000}]}
  - {name: bus_off_arm_0.5s, faults: [{kind: bus_off, bus: r_arm, dur_s: 0.5}]}
  - {name: bus_off_leg_20ms, faults: [{kind: bus_off, bus: l_leg, dur_s: 0.02}]}
  # ---- sensors --------------------------------------------------------------------------
  - {name: encoder_stuck_arm, faults: [{kind: encoder_stuck, joint: r_elbow}]}
  - {name: encoder_stuck_knee, faults: [{kind: encoder_stuck, joint: r_knee}]}
  - {name: encoder_spike_small, faults: [{kind: encoder_spike, joint: r_knee, amp_deg: 5, rate: 0.01}]}
  - {name: encoder_spike_large, faults: [{kind: encoder_spike, joint: r_knee, amp_deg: 45, rate: 0.05}]}
  - {name: loadcell_saturate_2kN, faults: [{kind: loadcell_saturate, joint: r_knee, limit_N: 2000}]}
  - {name: loadcell_saturate_500N, faults: [{kind: loadcell_saturate, joint: r_knee, limit_N: 500}]}
  - {name: loadcell_offset_200N, faults: [{kind: loadcell_offset, joint: r_knee, offset_N: 200}]}
  - {name: loadcell_offset_2kN, faults: [{kind: loadcell_offset, joint: r_knee, offset_N: 2000}]}
  - {name: loadcell_nan_arm, faults: [{kind: loadcell_nan, joint: r_elbow}],
     target: [balanced, degraded but up]}
  - {name: loadcell_nan_knee, faults: [{kind: loadcell_nan, joint: r_knee}],
     target: [controlled descent, degraded but up, balanced]}
  - {name: gyro_bias_5dps, faults: [{kind: gyro_bias, axis: y, bias_deg_s: 5}]}
  - {name: gyro_bias_30dps, faults: [{kind: gyro_bias, axis: y, bias_deg_s: 30}]}
  - {name: imu_dropout_frozen, faults: [{kind: imu_dropout, nan: 0}]}
  - {name: imu_dropout_nan, faults: [{kind: imu_dropout, nan: 1}]}
  - {name: accel_saturate_2g, faults: [{kind: accel_saturate, limit_m_s2: 19.6}]}
  - {name: accel_saturate_0.5g, faults: [{kind: accel_saturate, limit_m_s2: 4.9}]}
  # ---- hydraulics -----------------------------------------------------------------------
  - {name: supply_15MPa_sudden, faults: [{kind: supply_drop, to_MPa: 15, ramp_s: 0}],
     target: [balanced, degraded but up]}
  - {name: supply_15MPa_ramp, faults: [{kind: supply_drop, to_MPa: 15, ramp_s: 0.5}],
     target: [balanced, degraded but up]}
  - {name: supply_10MPa_sudden, faults: [{kind: supply_drop, to_MPa: 10, ramp_s: 0}]}
  - {name: supply_10MPa_ramp, faults: [{kind: supply_drop, to_MPa: 10, ramp_s: 1.0}]}
  - {name: valve_null_shift_5pct, faults: [{kind: valve_null_shift, joint: r_knee, shift_frac: 0.05}]}
  - {name: valve_null_shift_20pct, faults: [{kind: valve_null_shift, joint: r_knee, shift_frac: 0.20}]}
  - {name: valve_stuck_arm, faults: [{kind: valve_stuck, joint: r_elbow}]}
  - {name: valve_stuck_knee, faults: [{kind: valve_stuck, joint: r_knee}]}
  - {name: leakage_x10, faults: [{kind: leakage, joint: r_knee, leak_scale: 10}]}
  - {name: leakage_x100, faults: [{kind: leakage, joint: r_knee, leak_scale: 100}]}
  # ---- compute --------------------------------------------------------------------------
  - {name: wbc_overrun_1tick, faults: [{kind: wbc_overrun, ticks: 1}],
     target: [balanced, degraded but up]}
  - {name: wbc_overrun_5ticks, faults: [{kind: wbc_overrun, ticks: 5}]}
  - {name: wbc_overrun_50ticks, faults: [{kind: wbc_overrun, ticks: 50}]}
  # the WBC dies standing (after the push has settled), and while a push is coming
  # issue 21: the boards hold on their own (jctl JCTL_LOSS_HOLD): no fall, or a controlled descent
  - {name: wbc_dies, faults: [{kind: wbc_die, t_s: 3.5}],
     target: [balanced, degraded but up, controlled descent]}
  - {name: wbc_dies_before_push, faults: [{kind: wbc_die}],
     target: [balanced, degraded but up, controlled descent]}
  # issue 21: the same, a new WBC takes the robot back 1 s after the death (at 2.5 s, mid-recovery)
  - {name: wbc_dies_before_push_restart_1s, faults: [{kind: wbc_die, restart_after_s: 1.0}],
     target: [balanced, degraded but up]}
  # issue 21's own target, as it writes it: the WBC dies, a 10 N s chest push 1 s later
  # (52.36 N half-sine over 0.3 s = 10.0 N s, in place of push_back's 120 N = 22.9 N s)
  - {name: wbc_dies_push_10Ns, faults: [{kind: wbc_die}],
     pushes: [{link: chest, point_m: [0.0, 0.0, 0.25], force_N: [-52.36, 0.0, 0.0], t_s: 2.5,
               duration_s: 0.3, profile: half_sine}],
     target: [balanced, degraded but up]}
  - {name: joint_fw_dies, faults: [{kind: joint_fw_die}]}
  - {name: board_dead_arm, faults: [{kind: board_dead, joint: r_elbow}],
     target: [balanced, degraded but up]}
  # issue 21: two locked leg joints (> WBC_BOARD_MAX_LOCKED) -> DESCENT, a balance-aware lowering
  - {name: board_dead_two_hip_rot, faults: [{kind: board_dead, joint: r_hip_rot},
                                            {kind: board_dead, joint: l_hip_rot}],
     target: [controlled descent, degraded but up, balanced]}
  - {name: board_dead_leg, faults: [{kind: board_dead, joint: l_knee}],
     target: [controlled descent, degraded but up, balanced]}
  # ---- operator -------------------------------------------------------------------------
  - {name: cmd_flood_1kHz, faults: [{kind: cmd_flood, rate_hz: 1000}],
     target: [balanced, degraded but up]}
  - {name: cmd_flood_20kHz, faults: [{kind: cmd_flood, rate_hz: 20000}],
     target: [balanced, degraded but up]}
  - {name: cmd_stale_500ms, faults: [{kind: cmd_stale, age_ms: 500}], target: [balanced]}
  - {name: cmd_stale_20ms, faults: [{kind: cmd_stale, age_ms: 20}], target: [balanced]}
  - {name: cmd_replay, faults: [{kind: cmd_replay}], target: [balanced]}
  - {name: cmd_range_edge, faults: [{kind: cmd_range_edge}], target: [balanced, degraded but up]}
