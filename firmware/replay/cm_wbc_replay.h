/**
 * @file cm_wbc_replay.h
 * @brief Record format of the WBC golden vectors (docs/mcu.md): what `wbc_step` receives and
 *        returns, tick by tick. Written by the HIL image (cb_wbc_fw --record-golden) and by
 *        the replay images (tests/mcu/wbc_replay.c on x86-64, the Cortex-M7 and AArch64),
 *        read by the replays and by tests/mcu/wgolden_cmp.c. Fixed little-endian layout,
 *        packed field by field (no struct padding in the files), so every target reads and
 *        writes the same bytes. Header-only, no I/O.
 *
 * Input file (`wbc_in.bin`):
 *   header   CM_WBC_IN_HDR_LEN bytes: magic[8] "CBWGIN01", u32 header length, u32 record
 *            length, u32 period (us), u32 sizeof(wbc_input_t) and u32 sizeof(wbc_config_t) of
 *            the recorder, u32 reserved, then the whole wbc_config_t given to wbc_init
 *            (CM_WBC_CFG_LEN bytes);
 *   records  CM_WBC_IN_REC_LEN bytes each: a 16-byte tick header (u32 seq = the WBC's tick
 *            counter, +1 per wbc_step call, i32 lockstep tick, i32 application mode
 *            (cmd_mode_t), u16 commands accepted by the mode machine this tick, u16 flags
 *            CM_WBC_TICK_*) and the whole wbc_input_t (CM_WBC_INPUT_LEN bytes).
 *   The operator's commands and mode changes reach wbc_step only through wbc_input_t.cmd,
 *   so the record is everything the step depends on besides its own state, which a replay
 *   rebuilds by calling wbc_init with the recorded config and every record in order.
 * Output file (`wbc_hil.bin`, and each replay's): CM_WBC_OUT_HDR_LEN bytes of magic, then
 *   per tick CM_WBC_OUT_DOUBLES doubles and CM_WBC_OUT_INTS int32s (cm_wbc_pack_out), the
 *   whole wbc_output_t.
 */
#ifndef CM_WBC_REPLAY_H
#define CM_WBC_REPLAY_H

#include <stdint.h>
#include <string.h>

#include "wbc/wbc.h"

#define CM_WBC_MAGIC_IN "CBWGIN01"
#define CM_WBC_MAGIC_OUT "CBWGOLD3-------" /* 15 characters + NUL = the 16-byte header */
#define CM_WBC_OUT_HDR_LEN 16
#define CM_WBC_IN_FIXED 32 /* magic[8], 6 x u32 */
#define CM_WBC_TICK_HDR_LEN 16

/** Tick flags (informational: the replay does not need them). */
enum {
    CM_WBC_TICK_ACTUATING = 1u << 0, /**< the application sent the torques to the boards */
    CM_WBC_TICK_LATE = 1u << 1,      /**< first tick after a (scripted) overrun: ticks missed */
};

/* Packed sizes. A field added to wbc_input_t or wbc_config_t changes the struct size and
 * stops the build here: add it to cm_wbc_xfer_in / cm_wbc_xfer_cfg and to these sums. */
#define CM_WBC_TASK_CMD_LEN (1 + 8 * 15 + 8 * 3 + 1)
#define CM_WBC_CMD_LEN                                                                             \
    (4 + 4 + 8 * 9 + 8 * 4 + 8 * 3 + 8 * 2 + 8 * 2 + CB_MAX_TASKS * CM_WBC_TASK_CMD_LEN +          \
     8 * CB_N_JOINTS)
#define CM_WBC_INPUT_LEN                                                                           \
    (8 + 8 * 2 * CB_N_JOINTS + 8 * 6 + 1 + 8 * 7 + CB_MAX_CONTACTS + 2 * CB_N_JOINTS +             \
     CM_WBC_CMD_LEN + 9 * CB_N_JOINTS)
#define CM_WBC_IN_REC_LEN (CM_WBC_TICK_HDR_LEN + CM_WBC_INPUT_LEN)
#define CM_WBC_CFG_LEN                                                                             \
    (4 + (CB_MAX_CONTACTS + CB_MAX_TASKS) * (4 + 8 * 3) + 4 * CB_MAX_CONTACTS + 8 * 14 + 4 +       \
     8 * 2 + 8 * 3 * CB_N_JOINTS + 8 + 8 * CB_MAX_CONTACTS + 8 * 5 + 8 + 4 + 8 + 8 * 2 + 4 * 4 +   \
     8 * 21 + 4 * 2 + 8 * 4)
#define CM_WBC_IN_HDR_LEN (CM_WBC_IN_FIXED + CM_WBC_CFG_LEN)

/* The struct sizes these sums were checked against (identical on x86-64, AArch64 and ARM
 * EABI with -fno-short-enums: 8-byte aligned double and int64_t, 4-byte int and enum). */
_Static_assert(sizeof(int) == 4 && sizeof(wbc_mode_t) == 4, "int and enums: 4 bytes");
_Static_assert(sizeof(wbc_input_t) == 2144, "wbc_input_t changed: update cm_wbc_xfer_in");
_Static_assert(sizeof(wbc_config_t) == 2104, "wbc_config_t changed: update cm_wbc_xfer_cfg");
_Static_assert(sizeof(wbc_output_t) == 1648, "wbc_output_t changed: update cm_wbc_pack_out");

/* One transfer routine per struct for both directions (put = 1: struct -> bytes), so packing
 * and unpacking cannot disagree. In the put direction the struct is only read. */
static inline void cm_wbc_x(uint8_t *p, unsigned *o, void *v, unsigned n, int put)
{
    if (put) {
        memcpy(p + *o, v, n);
    } else {
        memcpy(v, p + *o, n);
    }
    *o += n;
}
#define CM_WBC_X(field) cm_wbc_x(p, &o, &(field), (unsigned)sizeof(field), put)

static inline unsigned cm_wbc_xfer_in(uint8_t *p, wbc_input_t *in, int put)
{
    unsigned o = 0;
    CM_WBC_X(in->t_us);
    CM_WBC_X(in->q_rad);
    CM_WBC_X(in->dq_rad_s);
    CM_WBC_X(in->gyro_rad_s);
    CM_WBC_X(in->accel_m_s2);
    CM_WBC_X(in->att_override);
    CM_WBC_X(in->att_quat_wb);
    CM_WBC_X(in->att_w_b_rad_s);
    CM_WBC_X(in->contact_active);
    CM_WBC_X(in->joint_active);
    CM_WBC_X(in->joint_traj);
    wbc_command_t *c = &in->cmd;
    int32_t mode = (int32_t)c->mode;
    cm_wbc_x(p, &o, &mode, 4, put);
    c->mode = put ? c->mode : (wbc_mode_t)mode;
    CM_WBC_X(c->flags);
    CM_WBC_X(c->com_target_w_m);
    CM_WBC_X(c->com_vel_target_w_m_s);
    CM_WBC_X(c->com_acc_target_w_m_s2);
    CM_WBC_X(c->kp_com_xy_N_m);
    CM_WBC_X(c->kd_com_xy_N_s_m);
    CM_WBC_X(c->kp_com_z_N_m);
    CM_WBC_X(c->kd_com_z_N_s_m);
    CM_WBC_X(c->heading_target_rad);
    CM_WBC_X(c->kp_yaw_Nm_rad);
    CM_WBC_X(c->kd_yaw_Nm_s_rad);
    CM_WBC_X(c->orient_target_rp_rad);
    CM_WBC_X(c->kp_orient_Nm_rad);
    CM_WBC_X(c->kd_orient_Nm_s_rad);
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        wbc_task_cmd_t *k = &c->task[t];
        CM_WBC_X(k->active);
        CM_WBC_X(k->target_w_m);
        CM_WBC_X(k->target_vel_w_m_s);
        CM_WBC_X(k->kp_N_m);
        CM_WBC_X(k->kd_N_s_m);
        CM_WBC_X(k->ff_force_w_N);
        CM_WBC_X(k->ext_force_w_N);
        CM_WBC_X(k->com_relative);
    }
    CM_WBC_X(c->q_ref_rad);
    CM_WBC_X(in->tau_meas_Nm); /* issue 26: the CoM / mass estimator's load-pin torques */
    CM_WBC_X(in->tau_meas_valid);
    return o;
}

static inline unsigned cm_wbc_xfer_cfg(uint8_t *p, wbc_config_t *c, int put)
{
    unsigned o = 0;
    CM_WBC_X(c->n_contacts);
    for (int i = 0; i < CB_MAX_CONTACTS; ++i) {
        CM_WBC_X(c->contact[i].link);
        CM_WBC_X(c->contact[i].p_local_m);
    }
    CM_WBC_X(c->contact_sole);
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        CM_WBC_X(c->task[t].link);
        CM_WBC_X(c->task[t].p_local_m);
    }
    CM_WBC_X(c->kp_com_xy_N_m);
    CM_WBC_X(c->kd_com_xy_N_s_m);
    CM_WBC_X(c->kp_com_z_N_m);
    CM_WBC_X(c->kd_com_z_N_s_m);
    CM_WBC_X(c->fuz_min_N);
    CM_WBC_X(c->fuz_max_N);
    CM_WBC_X(c->cop_limit_x_m);
    CM_WBC_X(c->cop_limit_y_m);
    CM_WBC_X(c->hull_margin_m);
    CM_WBC_X(c->min_com_height_m);
    CM_WBC_X(c->kp_yaw_Nm_rad);
    CM_WBC_X(c->kd_yaw_Nm_s_rad);
    CM_WBC_X(c->kp_orient_Nm_rad);
    CM_WBC_X(c->kd_orient_Nm_s_rad);
    CM_WBC_X(c->orient_link);
    CM_WBC_X(c->kp_task_N_m);
    CM_WBC_X(c->kd_task_N_s_m);
    CM_WBC_X(c->damping_Nm_s_rad);
    CM_WBC_X(c->posture_kp_Nm_rad);
    CM_WBC_X(c->tau_limit_Nm);
    CM_WBC_X(c->friction_mu);
    CM_WBC_X(c->normal_weight);
    CM_WBC_X(c->est.kp_rad_s);
    CM_WBC_X(c->est.ki_rad_s2);
    CM_WBC_X(c->est.accel_gate);
    CM_WBC_X(c->est.bias_max_rad_s);
    CM_WBC_X(c->est.kin_acc_cutoff_hz);
    CM_WBC_X(c->com_vel_cutoff_hz);
    CM_WBC_X(c->com_vel_from_jacobian);
    CM_WBC_X(c->dt_max_s);
    CM_WBC_X(c->cop_x_min_m);
    CM_WBC_X(c->cop_x_max_m);
    /* issue 26: the CoM / mass estimator (wbc_comest_config_t, 4 ints + 21 doubles) */
    CM_WBC_X(c->comest.enable);
    CM_WBC_X(c->comest.method);
    CM_WBC_X(c->comest.adapt_mass);
    CM_WBC_X(c->comest.mass_source);
    CM_WBC_X(c->comest.tau_s);
    CM_WBC_X(c->comest.tau_mass_s);
    CM_WBC_X(c->comest.ki_1_s);
    CM_WBC_X(c->comest.d_max_m);
    CM_WBC_X(c->comest.d_rate_m_s);
    CM_WBC_X(c->comest.m_max_rel);
    CM_WBC_X(c->comest.m_rate_rel_s);
    CM_WBC_X(c->comest.hold_s);
    CM_WBC_X(c->comest.push_hold_s);
    CM_WBC_X(c->comest.gyro_max_rad_s);
    CM_WBC_X(c->comest.acc_max_m_s2);
    CM_WBC_X(c->comest.dq_max_rad_s);
    CM_WBC_X(c->comest.cop_jump_m);
    CM_WBC_X(c->comest.vcom_max_m_s);
    CM_WBC_X(c->comest.min_foot_load);
    CM_WBC_X(c->comest.sole_margin_m);
    CM_WBC_X(c->comest.track_max_Nm);
    CM_WBC_X(c->comest.resid_max_Nm);
    CM_WBC_X(c->comest.fh_max_rel);
    CM_WBC_X(c->comest.fz_max_rel);
    CM_WBC_X(c->comest.fault_s);
    /* issue 21: the IMU cross-check (wbc_imuchk_config_t, 2 ints + 4 doubles) */
    CM_WBC_X(c->imuchk.enable);
    CM_WBC_X(c->imuchk.frozen_ticks);
    CM_WBC_X(c->imuchk.rate_thr_rad_s);
    CM_WBC_X(c->imuchk.rate_tau_s);
    CM_WBC_X(c->imuchk.foot_agree_rad_s);
    CM_WBC_X(c->imuchk.snap_period_s);
    return o;
}
#undef CM_WBC_X

/** Per-tick header of the input record. */
typedef struct {
    uint32_t seq;
    int32_t lockstep_tick;
    int32_t app_mode;
    uint16_t cmds_accepted;
    uint16_t flags;
} cm_wbc_tick_t;

/** Packs one input record (CM_WBC_IN_REC_LEN bytes). @return the bytes written. */
static inline unsigned cm_wbc_pack_tick(const cm_wbc_tick_t *t, const wbc_input_t *in, uint8_t *p)
{
    memcpy(p + 0, &t->seq, 4);
    memcpy(p + 4, &t->lockstep_tick, 4);
    memcpy(p + 8, &t->app_mode, 4);
    memcpy(p + 12, &t->cmds_accepted, 2);
    memcpy(p + 14, &t->flags, 2);
    return CM_WBC_TICK_HDR_LEN + cm_wbc_xfer_in(p + CM_WBC_TICK_HDR_LEN, (wbc_input_t *)in, 1);
}

/** Unpacks one input record. @return the bytes read (CM_WBC_IN_REC_LEN). */
static inline unsigned cm_wbc_unpack_tick(const uint8_t *p, cm_wbc_tick_t *t, wbc_input_t *in)
{
    memcpy(&t->seq, p + 0, 4);
    memcpy(&t->lockstep_tick, p + 4, 4);
    memcpy(&t->app_mode, p + 8, 4);
    memcpy(&t->cmds_accepted, p + 12, 2);
    memcpy(&t->flags, p + 14, 2);
    return CM_WBC_TICK_HDR_LEN + cm_wbc_xfer_in((uint8_t *)p + CM_WBC_TICK_HDR_LEN, in, 0);
}

/** Input-file header with the config given to wbc_init; CM_WBC_IN_HDR_LEN bytes.
 *  @return 0, or -1 if the packed sizes disagree with the CM_WBC_*_LEN sums (a format bug). */
static inline int cm_wbc_pack_in_hdr(const wbc_config_t *cfg, uint8_t *p)
{
    const uint32_t v[6] = {CM_WBC_IN_HDR_LEN,
                           CM_WBC_IN_REC_LEN,
                           CB_WBC_PERIOD_US,
                           (uint32_t)sizeof(wbc_input_t),
                           (uint32_t)sizeof(wbc_config_t),
                           0u};
    memcpy(p, CM_WBC_MAGIC_IN, 8);
    memcpy(p + 8, v, sizeof v);
    return cm_wbc_xfer_cfg(p + CM_WBC_IN_FIXED, (wbc_config_t *)cfg, 1) == CM_WBC_CFG_LEN ? 0 : -1;
}

/** Checks the header (magic, lengths) and reads the config. @return 0, or -1 if the file is
 *  not a WBC input recording of this format. */
static inline int cm_wbc_unpack_in_hdr(const uint8_t *p, wbc_config_t *cfg)
{
    uint32_t v[6];
    memcpy(v, p + 8, sizeof v);
    if (memcmp(p, CM_WBC_MAGIC_IN, 8) != 0 || v[0] != CM_WBC_IN_HDR_LEN ||
        v[1] != CM_WBC_IN_REC_LEN || v[2] != CB_WBC_PERIOD_US) {
        return -1;
    }
    return cm_wbc_xfer_cfg((uint8_t *)p + CM_WBC_IN_FIXED, cfg, 0) == CM_WBC_CFG_LEN ? 0 : -1;
}

/* ---- output record: the whole wbc_output_t ---- */
/* tau 34, f_u 3, f_P 3, zmp 3, cop 3, T_z 1, com 3, com_vel 3, f_S 8x3, contact_w 8x3,
 * f_F 4x3, task_w 4x3, base_moment 3, quat 4, bias 3, rpy 3, world_yaw 1, origin 3,
 * imu_resid 3 */
#define CM_WBC_OUT_DOUBLES                                                                         \
    (CB_N_JOINTS + 3 * 4 + 1 + 3 * 2 + 2 * 3 * CB_N_CONTACTS + 2 * 3 * CB_MAX_TASKS + 3 + 4 + 3 +  \
     3 + 1 + 3 + 3)
/* status, flags, mode, n_contacts_active, tau_saturated (bits, 2 words), contact_pushing and
 * contact_friction_ok (bits), imu_fault */
#define CM_WBC_OUT_INTS 9
#define CM_WBC_OUT_LEN (8 * CM_WBC_OUT_DOUBLES + 4 * CM_WBC_OUT_INTS)

/** Field groups of the output record, in record order: name, number of values. */
static const struct {
    const char *name;
    int n;
} cm_wbc_out_groups[] = {{"tau_Nm", CB_N_JOINTS},
                         {"f_u_N", 3},
                         {"f_P_N", 3},
                         {"zmp_w_m", 3},
                         {"cop_w_m", 3},
                         {"T_z_Nm", 1},
                         {"com_w_m", 3},
                         {"com_vel", 3},
                         {"f_S_N", 3 * CB_N_CONTACTS},
                         {"contact_w_m", 3 * CB_N_CONTACTS},
                         {"f_F_N", 3 * CB_MAX_TASKS},
                         {"task_w_m", 3 * CB_MAX_TASKS},
                         {"base_moment", 3},
                         {"quat_wb", 4},
                         {"gyro_bias", 3},
                         {"base_rpy", 3},
                         {"world_yaw", 1},
                         {"origin_est", 3},
                         {"imu_resid", 3}};
#define CM_WBC_OUT_N_GROUPS ((int)(sizeof cm_wbc_out_groups / sizeof cm_wbc_out_groups[0]))
static const char *const cm_wbc_out_ints[CM_WBC_OUT_INTS] = {
    "status",      "flags",   "mode",    "n_contacts", "tau_sat_0_31",
    "tau_sat_32_", "pushing", "fric_ok", "imu_fault"};

static inline void cm_wbc_pack_out(const wbc_output_t *out, uint8_t *p)
{
    unsigned o = 0;
#define CM_WBC_ADD(arr, cnt)                                                                       \
    do {                                                                                           \
        memcpy(p + o, (arr), sizeof(double) * (cnt));                                              \
        o += (unsigned)(sizeof(double) * (cnt));                                                   \
    } while (0)
    CM_WBC_ADD(out->tau_Nm, CB_N_JOINTS);
    CM_WBC_ADD(out->f_u_N, 3);
    CM_WBC_ADD(out->f_P_N, 3);
    CM_WBC_ADD(out->zmp_w_m, 3);
    CM_WBC_ADD(out->cop_w_m, 3);
    CM_WBC_ADD(&out->T_z_Nm, 1);
    CM_WBC_ADD(out->com_w_m, 3);
    CM_WBC_ADD(out->com_vel_w_m_s, 3);
    for (int k = 0; k < CB_N_CONTACTS; ++k) {
        CM_WBC_ADD(out->f_S_N[k], 3);
    }
    for (int k = 0; k < CB_N_CONTACTS; ++k) {
        CM_WBC_ADD(out->contact_w_m[k], 3);
    }
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        CM_WBC_ADD(out->f_F_N[t], 3);
    }
    for (int t = 0; t < CB_MAX_TASKS; ++t) {
        CM_WBC_ADD(out->task_w_m[t], 3);
    }
    CM_WBC_ADD(out->base_moment_Nm, 3);
    CM_WBC_ADD(out->quat_wb, 4);
    CM_WBC_ADD(out->gyro_bias_rad_s, 3);
    CM_WBC_ADD(out->base_rpy_w_rad, 3);
    CM_WBC_ADD(&out->world_yaw_rad, 1);
    CM_WBC_ADD(out->origin_est_m, 3);
    CM_WBC_ADD(out->imu_resid_rad_s, 3);
#undef CM_WBC_ADD
    uint32_t sat[2] = {0u, 0u}, push = 0u, fric = 0u;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        sat[j / 32] |= (out->tau_saturated[j] != 0) ? 1u << (j % 32) : 0u;
    }
    for (int k = 0; k < CB_N_CONTACTS; ++k) {
        push |= (out->contact_pushing[k] != 0) ? 1u << k : 0u;
        fric |= (out->contact_friction_ok[k] != 0) ? 1u << k : 0u;
    }
    const int32_t iv[CM_WBC_OUT_INTS] = {(int32_t)out->status,   (int32_t)out->flags,
                                         (int32_t)out->mode,     (int32_t)out->n_contacts_active,
                                         (int32_t)sat[0],        (int32_t)sat[1],
                                         (int32_t)push,          (int32_t)fric,
                                         (int32_t)out->imu_fault};
    memcpy(p + o, iv, sizeof iv);
}

_Static_assert(CB_N_JOINTS <= 64 && CB_N_CONTACTS <= 32, "bit masks of the output record");

#endif /* CM_WBC_REPLAY_H */
