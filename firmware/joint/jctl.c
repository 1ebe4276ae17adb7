/**
 * @file jctl.c
 * @brief Local joint torque controller (paper §IV-A, L1-L4), single precision.
 *
 * L4 design (docs/joint.md): with piston position x, chamber volumes V_a(x), V_b(x), areas
 * A_a, A_b and bulk modulus beta, the rod force F = p_a A_a - p_b A_b obeys
 *   dF/dt = beta (A_a/V_a Q_a - A_b/V_b Q_b) - beta (A_a^2/V_a + A_b^2/V_b) dL/dt.
 * The loop asks for dF/dt = dF_ref/dt + omega_c (e + omega_i int e), e = F_ref - F, with
 * F_ref the setpoint through a first-order reference filter, and inverts the valve orifice law
 * Q = kv x sqrt(land drop) for the spool position x. F is the actuator reaction recovered from
 * the force sensor by L3 (F = h(q) F_s, the sensor's own kinematics, docs/joint.md). Scheduling on
 * x and on the land drops makes the actuator-space force response the same at every joint angle
 * (the paper's "flat actuator response irrespective of the joint configuration"); the second term
 * is the rod-velocity flow compensation.
 */
#include "jctl.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "jctl_linkage.h"

#define JCTL_TWO_PI 6.28318531f
#define JCTL_MIN_ARM_M 1.0e-4f    /* guard for tau / r */
#define JCTL_MIN_DROP_FRAC 0.05f  /* land drop floor in the flow inversion: x (ps - pt) */
#define JCTL_MAX_GAP_US 20000     /* longer sample gaps restart the differentiator */
#define JCTL_MIN_SENSOR_GAIN 0.1f /* the model refuses load pins below it (fit_linkage.py) */
/* L2/L3 on by default; a build with -DJCTL_SENSOR_COMP_DEFAULT=0.0f ignores them everywhere
 * (only for the comparison run of docs/results/fidelity_l2l3.md: `make l2l3-compare`) */
#ifndef JCTL_SENSOR_COMP_DEFAULT
#define JCTL_SENSOR_COMP_DEFAULT 1.0f
#endif

cb_status_t jctl_config_default(jctl_config_t *cfg, int joint)
{
    if (cfg == NULL || joint < 0 || joint >= CB_N_JOINTS) {
        return CB_ERR_ARG;
    }
    memset(cfg, 0, sizeof(*cfg));
    /* the values and their reasons: jctl_params.def (docs/joint.md, "Tuning") */
#define JCTL_PARAM(field, def, lo, hi, unit, note) cfg->field = (def);
#include "jctl_params.def"
#undef JCTL_PARAM
#undef JCTL_PARAM_DERIVED
#undef JCTL_CLASS_GAINS
    cfg->sensor_comp = JCTL_SENSOR_COMP_DEFAULT;
    /* joint-space position gains at mid range, by actuator class (32/25/20/16 mm bore),
     * soft enough for the light links each class drives */
    static const float gains[4][3] = {
#define JCTL_CLASS_GAINS(cls, bore_mm, kp, kd, safe_kd) [cls] = {kp, kd, safe_kd},
#include "jctl_params.def"
#undef JCTL_PARAM
#undef JCTL_PARAM_DERIVED
#undef JCTL_CLASS_GAINS
    };
    int c = cb_joint_hw[joint].actuator_class;
    if (c < 0 || c > 3) {
        c = 3;
    }
    cfg->pos_kp_Nm_rad = gains[c][0];
    cfg->pos_kd_Nms_rad = gains[c][1];
    cfg->safe_kd_Nms_rad = gains[c][2];
    cfg->soft_limit_kp_Nm_rad = 2.0f * gains[c][0];
    cfg->encoder_counts_per_rev = 131072;
    cfg->encoder_zero_counts = 0;
    {
        /* lead = half of (first-order lag of the velocity filter + spool lag 2 zeta / w_n +
         * 1 tick): the full lag made the lightest links ring (docs/joint.md) */
        const cb_joint_hw_t *hw = &cb_joint_hw[joint];
        cfg->vel_lead_s =
            0.5f * (1.0f / (JCTL_TWO_PI * cfg->dq_filter_hz) +
                    2.0f * hw->valve_damping / (JCTL_TWO_PI * hw->valve_bandwidth_hz) +
                    (float)CB_JOINT_PERIOD_US * 1e-6f);
    }
    cfg->cmd_timeout_us = 3000;
    cfg->cmd_loss = JCTL_LOSS_DEFAULT;
    return CB_OK;
}

static int in_range(float v, float lo, float hi)
{
    return isfinite(v) && v >= lo && v <= hi;
}

cb_status_t jctl_init(jctl_t *self, int joint, const jctl_config_t *cfg)
{
    if (self == NULL || joint < 0 || joint >= CB_N_JOINTS) {
        return CB_ERR_ARG;
    }
    jctl_config_t def;
    if (cfg == NULL) {
        (void)jctl_config_default(&def, joint);
        cfg = &def;
    }
    int ok = 1; /* every number of jctl_params.def finite and in its [lo, hi] */
#define JCTL_PARAM(field, def, lo, hi, unit, note) ok = ok && in_range(cfg->field, lo, hi);
#define JCTL_PARAM_DERIVED(field, lo, hi, unit, note) ok = ok && in_range(cfg->field, lo, hi);
#include "jctl_params.def"
#undef JCTL_PARAM
#undef JCTL_PARAM_DERIVED
#undef JCTL_CLASS_GAINS
    if (!ok || cfg->encoder_counts_per_rev <= 0 || cfg->cmd_timeout_us <= 0 ||
        cfg->cmd_loss < JCTL_LOSS_DAMP || cfg->cmd_loss > JCTL_LOSS_LOCK) {
        return CB_ERR_RANGE;
    }
    memset(self, 0, sizeof(*self));
    self->joint = joint;
    self->cfg = *cfg;
    self->lp = &cb_linkage_poly[joint];
    self->hw = &cb_joint_hw[joint];
    const cb_joint_hw_t *hw = self->hw;

    self->omega_c = JCTL_TWO_PI * cfg->force_bw_hz;
    self->omega_i = JCTL_TWO_PI * cfg->force_ki_hz;
    self->omega_r = JCTL_TWO_PI * cfg->ref_bw_hz;
    /* joint-space gains at mid range -> constant actuator-space gains: K_L = K_q / r_mid^2 */
    float r_mid = jlink_moment_arm_m(self->lp, 0.5f * (hw->q_lower_rad + hw->q_upper_rad));
    float inv_r2 = 1.0f / (r_mid * r_mid);
    self->kp_L_N_m = cfg->pos_kp_Nm_rad * inv_r2;
    self->kd_L_N_s_m = cfg->pos_kd_Nms_rad * inv_r2;
    self->safe_kd_N_s_m = cfg->safe_kd_Nms_rad * inv_r2;
    self->lim_kp_N_m = cfg->soft_limit_kp_Nm_rad * inv_r2;
    self->q_soft_lo = hw->q_lower_rad + cfg->soft_limit_margin_rad;
    self->q_soft_hi = hw->q_upper_rad - cfg->soft_limit_margin_rad;
    self->L_soft_lo = jlink_rod_length_m(self->lp, self->q_soft_lo);
    self->L_soft_hi = jlink_rod_length_m(self->lp, self->q_soft_hi);
    self->q_fault_lo = hw->q_lower_rad - cfg->q_range_margin_rad;
    self->q_fault_hi = hw->q_upper_rad + cfg->q_range_margin_rad;
    self->rad_per_count = JCTL_TWO_PI / (float)cfg->encoder_counts_per_rev;
    self->i_rated = hw->valve_rated_current_A;
    /* rod speed the valve delivers at full opening with half the supply across the lands */
    self->v_lim_m_s = cfg->pos_vmax_frac * hw->valve_kv_m3_s_sqrtPa *
                      sqrtf(0.5f * (CB_HW_SUPPLY_PA - CB_HW_TANK_PA)) / hw->area_a_m2;
    if (self->cfg.force_max_N <= 0.0f) {
        self->cfg.force_max_N = 1.5f * CB_HW_SUPPLY_PA * hw->area_a_m2;
    }
    return CB_OK;
}

float jctl_counts_to_rad(const jctl_t *self, int32_t counts)
{
    return (float)(counts - self->cfg.encoder_zero_counts) * self->rad_per_count;
}

static float clampf(float v, float lo, float hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

/* Faults whose cause is present in this tick (sensors, time, command). */
static uint32_t present_faults(jctl_t *s, const jctl_input_t *in, float q, int new_cmd,
                               int64_t age_us)
{
    uint32_t f = 0;
    if (s->have_sample && in->t_us <= s->t_prev_us) {
        f |= JCTL_FAULT_TIME;
    }
    if (!(q >= s->q_fault_lo && q <= s->q_fault_hi)) {
        f |= JCTL_FAULT_ENCODER;
    }
    if (!in_range(in->rod_force_N, -s->cfg.force_max_N, s->cfg.force_max_N)) {
        f |= JCTL_FAULT_FORCE;
    }
    if (in->has_pressure) {
        const float pmax = 1.5f * CB_HW_SUPPLY_PA;
        if (!in_range(in->p_a_Pa, -1.0e5f, pmax) || !in_range(in->p_b_Pa, -1.0e5f, pmax)) {
            f |= JCTL_FAULT_PRESSURE;
        }
    }
    if (s->have_cmd) {
        const jctl_command_t *c = &in->cmd;
        if (age_us > (int64_t)s->cfg.cmd_timeout_us) {
            f |= JCTL_FAULT_CMD_TIMEOUT;
        }
        if (new_cmd || (s->faults & JCTL_FAULT_CMD_INVALID)) {
            int ok = c->mode <= JCTL_MODE_VELOCITY && isfinite(c->tau_des_Nm) &&
                     isfinite(c->dq_des_rad_s) &&
                     in_range(c->q_des_rad, s->hw->q_lower_rad - 0.5f, s->hw->q_upper_rad + 0.5f);
            if (!ok) {
                f |= JCTL_FAULT_CMD_INVALID;
            }
        }
    }
    return f;
}

/* Time and differentiation of the encoder. @return the step's dt (s), 0 after a gap */
static float update_rate(jctl_t *s, const jctl_input_t *in, float q)
{
    /* time and differentiation of the encoder (backward difference + first-order low-pass) */
    int64_t dt_us = s->have_sample ? in->t_us - s->t_prev_us : 0;
    if (dt_us > 0 && dt_us <= JCTL_MAX_GAP_US) {
        float dt = (float)dt_us * 1.0e-6f;
        float wdt = JCTL_TWO_PI * s->cfg.dq_filter_hz * dt;
        float raw = (q - s->q_prev) / dt;
        float dq_old = s->dq_f;
        s->dq_f += (wdt / (1.0f + wdt)) * (raw - s->dq_f);
        /* acceleration of the filtered velocity, filtered again (for the flow lead term) */
        s->ddq_f += (wdt / (1.0f + wdt)) * ((s->dq_f - dq_old) / dt - s->ddq_f);
    } else if (dt_us > JCTL_MAX_GAP_US || !s->have_sample) {
        s->dq_f = 0.0f;
        s->ddq_f = 0.0f;
    }
    return (dt_us > 0 && dt_us <= JCTL_MAX_GAP_US) ? (float)dt_us * 1.0e-6f : 0.0f;
}

/* Command bookkeeping, latched faults, mode selection. @return the active mode; *flags */
static jctl_active_t supervise(jctl_t *s, const jctl_input_t *in, float q, uint32_t *flags_out)
{
    /* command bookkeeping: t_us <= 0 means "no command yet" (zeroed slot) */
    int new_cmd = 0;
    if (in->cmd.t_us > 0 && (!s->have_cmd || in->cmd.t_us != s->cmd_t_us)) {
        new_cmd = 1;
        s->have_cmd = 1;
        s->cmd_t_us = in->cmd.t_us;
    }
    const int64_t age_us = in->t_us - s->cmd_t_us;

    uint32_t now = present_faults(s, in, q, new_cmd, age_us);
    if (new_cmd && in->cmd.clear_faults) {
        s->faults = 0; /* only causes still present survive (re-latched just below) */
    }
    s->faults |= now;
    /* the torque a hold would keep: that of the last valid command (before any limit) */
    if (new_cmd && !(now & JCTL_FAULT_CMD_INVALID)) {
        s->tau_last_Nm = in->cmd.mode == JCTL_MODE_OFF ? 0.0f : in->cmd.tau_des_Nm;
    }
    if (!(now & JCTL_FAULT_TIME)) {
        s->t_prev_us = in->t_us;
        s->q_prev = q;
        s->have_sample = 1;
    }

    /* mode selection */
    jctl_active_t act;
    uint32_t flags = 0;
    if (s->faults & JCTL_FAULTS_NULL) {
        act = JCTL_ACTIVE_NULL;
    } else if (s->faults & JCTL_FAULT_CMD_INVALID) {
        act = JCTL_ACTIVE_SAFE_DAMP;
    } else if (s->faults & JCTL_FAULT_CMD_TIMEOUT) {
        act = s->cfg.cmd_loss == JCTL_LOSS_HOLD   ? JCTL_ACTIVE_HOLD
              : s->cfg.cmd_loss == JCTL_LOSS_LOCK ? JCTL_ACTIVE_NULL
                                                  : JCTL_ACTIVE_SAFE_DAMP;
    } else if (!s->have_cmd) {
        act = JCTL_ACTIVE_OFF;
        flags |= JCTL_FLAG_NO_COMMAND;
    } else {
        act = (jctl_active_t)in->cmd.mode;
    }
    if (s->faults & JCTL_FAULT_CMD_TIMEOUT) {
        flags |= JCTL_FLAG_CMD_STALE;
    }
    *flags_out = flags;
    return act;
}

/* Actuator-space and sensor kinematics at q (polynomials, §IV-A): rod length L, moment arm
 * r, sensor gain g(q) and its inverse h(q). */
static void kinematics(const jctl_t *s, float q, float *L_out, float *r_out, float *g_out,
                       float *h_out)
{
    /* actuator-space and sensor kinematics (polynomials, §IV-A) */
    float L, r, g_s, h_s;
    jlink_eval_all(s->lp, q, &L, &r, &g_s, &h_s);
    if (fabsf(r) < JCTL_MIN_ARM_M) {
        r = r < 0.0f ? -JCTL_MIN_ARM_M : JCTL_MIN_ARM_M;
    }
    if (s->cfg.sensor_comp < 0.5f) { /* comparison only: sensor reading taken as rod force */
        g_s = 1.0f;
        h_s = 1.0f;
    }
    /* the tables keep g in [0.42, 1] over the range; guard the extrapolation beyond it */
    g_s = clampf(g_s, JCTL_MIN_SENSOR_GAIN, 1.5f);
    h_s = clampf(h_s, 1.0f / 1.5f, 1.0f / JCTL_MIN_SENSOR_GAIN);
    *L_out = L;
    *r_out = r;
    *g_out = g_s;
    *h_out = h_s;
}

/* L1 (+ the outer loops in actuator space): the actuator force setpoint F_des = tau / r(q)
 * plus position / velocity / damping terms, soft limits, the supply's force capacity. */
static float l1_force(jctl_t *s, const jctl_input_t *in, jctl_active_t act, float q, float L,
                      float r, float vL, uint32_t *flags)
{
    const cb_joint_hw_t *hw = s->hw;
    /* L1 (+ outer loops in actuator space) */
    const jctl_command_t *c = &in->cmd;
    float f_des = 0.0f;
    float tau_ff = 0.0f;
    if (act != JCTL_ACTIVE_SAFE_DAMP) {
        tau_ff = act == JCTL_ACTIVE_HOLD ? s->tau_hold_Nm : c->tau_des_Nm;
        if (fabsf(tau_ff) > hw->effort_Nm) {
            tau_ff = clampf(tau_ff, -hw->effort_Nm, hw->effort_Nm);
            *flags |= JCTL_FLAG_TAU_LIMIT;
        }
        f_des = tau_ff / r; /* L1: F = tau / r(q) */
    }
    switch (act) {
    case JCTL_ACTIVE_POSITION: {
        /* actuator-space PD written as a rod-velocity servo, the velocity reference limited
         * to what the valve can deliver (a PD on a large step would saturate the flow and
         * lose its damping): v_ref = dL_des + kp/kd (L_des - L) */
        float Ld, rd;
        jlink_eval(s->lp, c->q_des_rad, &Ld, &rd);
        float v_ref = rd * c->dq_des_rad_s;
        if (s->kd_L_N_s_m > 0.0f) {
            v_ref += (s->kp_L_N_m / s->kd_L_N_s_m) * (Ld - L);
            f_des += s->kd_L_N_s_m * (clampf(v_ref, -s->v_lim_m_s, s->v_lim_m_s) - vL);
        } else {
            f_des += s->kp_L_N_m * (Ld - L);
        }
        break;
    }
    case JCTL_ACTIVE_VELOCITY:
        f_des += s->kd_L_N_s_m * (clampf(r * c->dq_des_rad_s, -s->v_lim_m_s, s->v_lim_m_s) - vL);
        break;
    case JCTL_ACTIVE_HOLD: /* POSITION's servo on the held rod length, dq_des = 0 */
        if (s->kd_L_N_s_m > 0.0f) {
            const float v_ref = (s->kp_L_N_m / s->kd_L_N_s_m) * (s->L_hold_m - L);
            f_des += s->kd_L_N_s_m * (clampf(v_ref, -s->v_lim_m_s, s->v_lim_m_s) - vL);
        } else {
            f_des += s->kp_L_N_m * (s->L_hold_m - L);
        }
        break;
    case JCTL_ACTIVE_SAFE_DAMP: f_des = -s->safe_kd_N_s_m * vL; break;
    default: break;
    }
    /* soft joint limits: actuator-space spring, plus damping while moving further in */
    if (q < s->q_soft_lo || q > s->q_soft_hi) {
        float dL = (q < s->q_soft_lo ? s->L_soft_lo : s->L_soft_hi) - L;
        f_des += s->lim_kp_N_m * dL;
        if (vL * dL < 0.0f) {
            f_des -= s->kd_L_N_s_m * vL;
        }
        *flags |= JCTL_FLAG_SOFT_LIMIT;
    }
    const float f_cap_ext = CB_HW_SUPPLY_PA * hw->area_a_m2;
    const float f_cap_ret = CB_HW_SUPPLY_PA * hw->area_b_m2;
    f_des = clampf(f_des, -f_cap_ret, f_cap_ext);
    return f_des;
}

/* L4: the force loop in actuator space, F_des -> servo-valve spool (fraction of rated). */
static float l4_force_loop(jctl_t *s, const jctl_input_t *in, float f_des, float f_meas, float L,
                           float r, float vL, float dt_s, uint32_t *flags)
{
    const cb_joint_hw_t *hw = s->hw;
    const float f_cap_ext = CB_HW_SUPPLY_PA * hw->area_a_m2;
    /* L4: force loop in actuator space */
    /* 2-DOF loop: the setpoint (1 kHz staircase from the WBC) goes through a first-order
     * reference filter at ref_bw_hz; its derivative is fed forward, so the nominal response
     * follows f_ref without the integrator-loop lag, and feedback acts on f_ref - F. */
    const float wr_dt = s->omega_r * dt_s;
    const float df_ref = s->omega_r * (f_des - s->f_ref) / (1.0f + wr_dt); /* dF_ref/dt */
    s->f_ref += df_ref * dt_s;
    const float e = s->f_ref - f_meas;
    const float x = clampf(L - hw->len_retracted_m, 0.0f, hw->stroke_m);
    const float Va = hw->hose_volume_m3 + hw->area_a_m2 * x;
    const float Vb = hw->hose_volume_m3 + hw->area_b_m2 * (hw->stroke_m - x);
    const float ga = hw->area_a_m2 / Va, gb = hw->area_b_m2 / Vb;
    /* required  A_a/V_a Q_a - A_b/V_b Q_b  (m^3/s per m^3 ... i.e. 1/s * m^2 units) */
    /* rod-velocity flow compensation, with the velocity predicted over the lag of the
     * velocity filter and of the valve spool (vel_lead_s) */
    const float v_pred = vL + s->cfg.vel_lead_s * r * s->ddq_f;
    float demand = (s->omega_c * (e + s->integ) + s->cfg.ref_ff * df_ref) / CB_HW_BULK_MODULUS_PA +
                   s->cfg.vel_comp * v_pred * (ga * hw->area_a_m2 + gb * hw->area_b_m2);
    /* land pressure drops: measured chamber pressures, or (no pressure sensors) estimated
     * from the rod force with p_a + p_b = ps + pt (chambers symmetric about mid pressure) */
    float pa, pb;
    if (in->has_pressure && s->cfg.use_pressure > 0.5f) {
        pa = in->p_a_Pa;
        pb = in->p_b_Pa;
    } else {
        pa = (f_meas + hw->area_b_m2 * (CB_HW_SUPPLY_PA + CB_HW_TANK_PA)) /
             (hw->area_a_m2 + hw->area_b_m2);
        pb = CB_HW_SUPPLY_PA + CB_HW_TANK_PA - pa;
    }
    /* null-leakage feed-forward: each land is a laminar conductance c_l (catalogue) */
    {
        const float cl = s->cfg.leak_comp * hw->valve_leakage_m3_s_Pa;
        const float leak_a = cl * (CB_HW_SUPPLY_PA + CB_HW_TANK_PA - 2.0f * pa);
        const float leak_b = cl * (CB_HW_SUPPLY_PA + CB_HW_TANK_PA - 2.0f * pb);
        demand -= ga * leak_a - gb * leak_b;
    }
    const float drop_min = JCTL_MIN_DROP_FRAC * (CB_HW_SUPPLY_PA - CB_HW_TANK_PA);
    float da, db;
    if (demand >= 0.0f) { /* spool > 0: P -> A, B -> T */
        da = CB_HW_SUPPLY_PA - pa;
        db = pb - CB_HW_TANK_PA;
    } else { /* spool < 0: A -> T, P -> B */
        da = pa - CB_HW_TANK_PA;
        db = CB_HW_SUPPLY_PA - pb;
    }
    const float sa = sqrtf(da > drop_min ? da : drop_min);
    const float sb = sqrtf(db > drop_min ? db : drop_min);
    const float gain = hw->valve_kv_m3_s_sqrtPa * (ga * sa + gb * sb);
    float spool = demand / gain;
    const float smax = s->cfg.i_max_frac;
    int sat = 0;
    if (spool > smax) {
        spool = smax;
        sat = 1;
    } else if (spool < -smax) {
        spool = -smax;
        sat = -1;
    }
    /* conditional integration (anti-windup): only when not pushing further into saturation */
    /* conditional integration (anti-windup): not while pushing further into saturation */
    if (s->omega_i > 0.0f && !((sat > 0 && e > 0.0f) || (sat < 0 && e < 0.0f))) {
        s->integ = clampf(s->integ + s->omega_i * e * dt_s, -f_cap_ext, f_cap_ext);
    }
    if (sat) {
        *flags |= JCTL_FLAG_I_SAT;
    }
    return spool;
}

cb_status_t jctl_step(jctl_t *s, const jctl_input_t *in, jctl_output_t *out)
{
    if (out != NULL) {
        memset(out, 0, sizeof(*out));
    }
    if (s == NULL || in == NULL || out == NULL) {
        return CB_ERR_ARG;
    }
    const float q = jctl_counts_to_rad(s, in->encoder_counts);
    const float dt_s = update_rate(s, in, q);

    uint32_t flags;
    const jctl_active_t act = supervise(s, in, q, &flags);

    float L, r, g_s, h_s;
    kinematics(s, q, &L, &r, &g_s, &h_s);
    const float vL = r * s->dq_f; /* rod velocity dL/dt */
    /* L3: sensor reading -> actuator reaction force, F = h(q) F_s */
    const float f_meas = h_s * in->rod_force_N;

    out->q_rad = q;
    out->dq_rad_s = s->dq_f;
    out->force_meas_N = f_meas;
    out->tau_meas_Nm = r * f_meas;
    out->faults = s->faults;
    out->active = (uint8_t)act;
    if ((uint8_t)act != s->prev_active) {
        if (act == JCTL_ACTIVE_HOLD) { /* latch where the board is now, and the torque */
            s->L_hold_m = L;
            s->tau_hold_Nm = s->tau_last_Nm;
        }
        s->integ = 0.0f;
        s->f_ref = f_meas;
        s->prev_active = (uint8_t)act;
    }

    if (act == JCTL_ACTIVE_OFF || act == JCTL_ACTIVE_NULL) {
        s->integ = 0.0f;
        out->flags = flags;
        return s->faults ? CB_ERR_FAULT : CB_OK;
    }

    const float f_des = l1_force(s, in, act, q, L, r, vL, &flags);
    /* L2: desired reaction on the force sensor, F_s,des = g(q) F_des. The loop below tracks
     * the L3 actuator reaction to the L1 actuator force (§IV-A step iv) in actuator space,
     * which keeps the response flat; fs_des is what the sensor reads at perfect tracking. */
    const float fs_des = g_s * f_des;

    const float spool = l4_force_loop(s, in, f_des, f_meas, L, r, vL, dt_s, &flags);
    out->valve_current_A = spool * s->i_rated;
    out->force_des_N = f_des;
    out->sensor_des_N = fs_des;
    out->flags = flags;
    return s->faults ? CB_ERR_FAULT : CB_OK;
}
