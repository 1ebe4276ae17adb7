/**
 * @file hyd.c
 * @brief Servo valve + cylinder + linkage model of one CB joint (docs/hydraulics.md).
 *
 * Per sub-step h (dt split so that h <= max_substep_s):
 *   spool   x'' = w^2 (u - x) - 2 zeta w x',  u = i / i_rated    exact transition matrix for
 *           the held current (zeta < 1), backward Euler otherwise; stop at +-spool_max
 *   lands   Q_a = kv [x+ g(ps - p_a) - x- g(p_a - pt)] + c_l (ps - p_a) - c_l (p_a - pt)
 *           Q_b = kv [x- g(ps - p_b) - x+ g(p_b - pt)] + c_l (ps - p_b) - c_l (p_b - pt)
 *           g(d) = d / (d^2 + d_lam^2)^(1/4)  (sign(d) sqrt|d| away from d = 0, linear near it)
 *   chambers dp_a/dt = beta / V_a (Q_a - A_a dL/dt),  dp_b/dt = beta / V_b (Q_b + A_b dL/dt)
 *           backward Euler per chamber, scalar Newton (the residual's slope is >= 1).
 *   linkage L(q) = |R(axis, q) c - p|, r = dL/dq = (R c - p) . (axis x R c) / L, tau = r F_rod.
 */
#include "hyd.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define HYD_PI 3.14159265358979323846

static void rotate(const double k[3], double q, const double v[3], double out[3])
{
    double c = cos(q), s = sin(q);
    double kxv[3] = {k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2],
                     k[0] * v[1] - k[1] * v[0]};
    double kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
    for (int i = 0; i < 3; ++i) {
        out[i] = v[i] * c + kxv[i] * s + k[i] * kv * (1.0 - c);
    }
}

static void geometry(const double axis[3], const double pp[3], const double cp[3], double q,
                     double *len, double *arm)
{
    double rc[3];
    rotate(axis, q, cp, rc);
    double d[3] = {rc[0] - pp[0], rc[1] - pp[1], rc[2] - pp[2]};
    double w[3] = {axis[1] * rc[2] - axis[2] * rc[1], axis[2] * rc[0] - axis[0] * rc[2],
                   axis[0] * rc[1] - axis[1] * rc[0]};
    double L = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    *len = L;
    *arm = (d[0] * w[0] + d[1] * w[1] + d[2] * w[2]) / L;
}

double hyd_rod_length_m(int joint, double q_rad)
{
    if (joint < 0 || joint >= CB_N_JOINTS) {
        return NAN;
    }
    const cb_actuator_desc_t *a = &cb_actuators[joint];
    double L, r;
    geometry(cb_joints[joint].axis, a->parent_pin_m, a->child_pin_m, q_rad, &L, &r);
    return L;
}

double hyd_moment_arm_m(int joint, double q_rad)
{
    if (joint < 0 || joint >= CB_N_JOINTS) {
        return NAN;
    }
    const cb_actuator_desc_t *a = &cb_actuators[joint];
    double L, r;
    geometry(cb_joints[joint].axis, a->parent_pin_m, a->child_pin_m, q_rad, &L, &r);
    return r;
}

static double sensor_gain(int kind, const double axis[3], const double pp[3], const double cp[3],
                          const double n0[3], double q)
{
    if (kind == CB_SENSOR_ROD_LOAD_CELL) {
        return 1.0;
    }
    double rc[3], n[3];
    rotate(axis, q, cp, rc);
    if (kind == CB_SENSOR_ROD_END_LOAD_PIN) {
        rotate(axis, q, n0, n); /* fixed in the child link */
    } else {
        n[0] = n0[0];
        n[1] = n0[1];
        n[2] = n0[2];
    }
    double d[3] = {rc[0] - pp[0], rc[1] - pp[1], rc[2] - pp[2]};
    double L = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    return (d[0] * n[0] + d[1] * n[1] + d[2] * n[2]) / L;
}

double hyd_sensor_gain(int joint, double q_rad)
{
    if (joint < 0 || joint >= CB_N_JOINTS) {
        return NAN;
    }
    const cb_actuator_desc_t *a = &cb_actuators[joint];
    return sensor_gain(a->sensor, cb_joints[joint].axis, a->parent_pin_m, a->child_pin_m,
                       a->sensor_axis, q_rad);
}

double hyd_params_sensor_gain(const hyd_params_t *p, double q_rad)
{
    return sensor_gain(p->sensor, p->axis, p->parent_pin_m, p->child_pin_m, p->sensor_axis, q_rad);
}

double hyd_params_rod_length_m(const hyd_params_t *p, double q_rad)
{
    double L, r;
    geometry(p->axis, p->parent_pin_m, p->child_pin_m, q_rad, &L, &r);
    return L;
}

double hyd_params_moment_arm_m(const hyd_params_t *p, double q_rad)
{
    double L, r;
    geometry(p->axis, p->parent_pin_m, p->child_pin_m, q_rad, &L, &r);
    return r;
}

static void chamber_volumes(const hyd_params_t *p, double L, double *va, double *vb, double *xp)
{
    double x = L - p->len_retracted_m;
    x = x < 0.0 ? 0.0 : (x > p->stroke_m ? p->stroke_m : x);
    *xp = x;
    *va = p->hose_volume_m3 + p->area_a_m2 * x;
    *vb = p->hose_volume_m3 + p->area_b_m2 * (p->stroke_m - x);
}

double hyd_stiffness_N_m(const hyd_params_t *p, double rod_length_m)
{
    double va, vb, x;
    chamber_volumes(p, rod_length_m, &va, &vb, &x);
    return p->bulk_modulus_Pa *
           (p->area_a_m2 * p->area_a_m2 / va + p->area_b_m2 * p->area_b_m2 / vb);
}

double hyd_reflected_inertia_kgm2(const hyd_params_t *p, double q_rad)
{
    double r = hyd_params_moment_arm_m(p, q_rad);
    return p->piston_mass_kg * r * r;
}

cb_status_t hyd_params_default(int joint, hyd_params_t *p)
{
    if (p == NULL || joint < 0 || joint >= CB_N_JOINTS) {
        return CB_ERR_ARG;
    }
    memset(p, 0, sizeof(*p));
    const cb_joint_desc_t *j = &cb_joints[joint];
    const cb_actuator_desc_t *a = &cb_actuators[joint];
    const cb_valve_desc_t *v = &cb_valves[a->valve];
    for (int i = 0; i < 3; ++i) {
        p->axis[i] = j->axis[i];
        p->parent_pin_m[i] = a->parent_pin_m[i];
        p->child_pin_m[i] = a->child_pin_m[i];
        p->sensor_axis[i] = a->sensor_axis[i];
    }
    p->sensor = a->sensor;
    p->q_lower_rad = j->lower_rad;
    p->q_upper_rad = j->upper_rad;
    p->area_a_m2 = 0.25 * HYD_PI * a->bore_m * a->bore_m;
    p->area_b_m2 = p->area_a_m2 - 0.25 * HYD_PI * a->rod_m * a->rod_m;
    p->stroke_m = a->stroke_m;
    /* the stroke covers the range of motion with equal margins at both ends */
    double lmin = INFINITY, lmax = -INFINITY;
    for (int k = 0; k <= 400; ++k) {
        double q = j->lower_rad + (j->upper_rad - j->lower_rad) * k / 400.0;
        double L = hyd_params_rod_length_m(p, q);
        lmin = fmin(lmin, L);
        lmax = fmax(lmax, L);
    }
    p->len_retracted_m = lmin - 0.5 * (a->stroke_m - (lmax - lmin));
    p->hose_volume_m3 = a->hose_volume_m3;
    p->bulk_modulus_Pa = CB_BULK_MODULUS_PA;
    p->viscous_N_s_m = a->viscous_friction_N_s_m;
    p->coulomb_N = a->coulomb_friction_N;
    p->coulomb_v_eps_m_s = 0.02; /* explicit-coupling limit: Fc / v_eps * dt / m_eff < 2 (docs) */
    p->piston_mass_kg = a->piston_mass_kg;
    p->supply_Pa = CB_SUPPLY_PA;
    p->tank_Pa = CB_TANK_PA;
    p->rated_current_A = v->rated_current_A;
    p->rated_flow_m3_s = v->rated_flow_m3_s;
    p->rated_dp_Pa = v->rated_dp_Pa;
    p->spool_bandwidth_hz = v->bandwidth_hz;
    p->spool_damping = v->damping;
    p->leakage_m3_s_Pa = v->leakage_m3_s_Pa;
    p->spool_max = 1.0;
    p->dp_laminar_Pa = 5.0e4;
    p->p_min_Pa = 1.0e3;
    p->max_substep_s = 100.0e-6;
    return CB_OK;
}

static int pos_finite(double x)
{
    return isfinite(x) && x > 0.0;
}

cb_status_t hyd_init(hyd_actuator_t *a, int joint, const hyd_params_t *p)
{
    if (a == NULL || joint < 0 || joint >= CB_N_JOINTS) {
        return CB_ERR_ARG;
    }
    hyd_params_t def;
    if (p == NULL) {
        (void)hyd_params_default(joint, &def);
        p = &def;
    }
    if (!pos_finite(p->area_a_m2) || !pos_finite(p->area_b_m2) || p->area_b_m2 > p->area_a_m2 ||
        !pos_finite(p->stroke_m) || !pos_finite(p->hose_volume_m3) ||
        !pos_finite(p->bulk_modulus_Pa) || !(p->viscous_N_s_m >= 0.0) || !(p->coulomb_N >= 0.0) ||
        !pos_finite(p->coulomb_v_eps_m_s) || !pos_finite(p->supply_Pa) ||
        !(p->tank_Pa >= 0.0 && p->tank_Pa < p->supply_Pa) || !pos_finite(p->rated_current_A) ||
        !pos_finite(p->rated_flow_m3_s) || !pos_finite(p->rated_dp_Pa) ||
        !pos_finite(p->spool_bandwidth_hz) || !pos_finite(p->spool_damping) ||
        !(p->leakage_m3_s_Pa >= 0.0) || !pos_finite(p->spool_max) ||
        !pos_finite(p->dp_laminar_Pa) || !(p->p_min_Pa >= 0.0) || !pos_finite(p->max_substep_s) ||
        !isfinite(p->len_retracted_m) ||
        !(p->sensor >= CB_SENSOR_ROD_LOAD_CELL && p->sensor <= CB_SENSOR_ROD_END_LOAD_PIN)) {
        return CB_ERR_RANGE;
    }
    if (p->sensor != CB_SENSOR_ROD_LOAD_CELL) {
        /* a load pin must keep a usable sensitivity (L3 divides by it) over the range */
        const double *n = p->sensor_axis;
        if (!(fabs(n[0] * n[0] + n[1] * n[1] + n[2] * n[2] - 1.0) < 1e-6)) {
            return CB_ERR_RANGE;
        }
        for (int k = 0; k <= 100; ++k) {
            double q = p->q_lower_rad + (p->q_upper_rad - p->q_lower_rad) * k / 100.0;
            if (!(hyd_params_sensor_gain(p, q) >= 0.1)) {
                return CB_ERR_RANGE;
            }
        }
    }
    memset(a, 0, sizeof(*a));
    a->p = *p;
    a->joint = joint;
    /* rated flow through two lands in series at rated_dp: each land drops rated_dp / 2 */
    a->kv = p->rated_flow_m3_s / sqrt(0.5 * p->rated_dp_Pa);
    a->p_b = 0.5 * (p->supply_Pa + p->tank_Pa);
    a->p_a = a->p_b * p->area_b_m2 / p->area_a_m2;
    return CB_OK;
}

cb_status_t hyd_set_pressures(hyd_actuator_t *a, double p_a_Pa, double p_b_Pa)
{
    if (a == NULL) {
        return CB_ERR_ARG;
    }
    if (!isfinite(p_a_Pa) || !isfinite(p_b_Pa)) {
        return CB_ERR_NAN;
    }
    a->p_a = p_a_Pa;
    a->p_b = p_b_Pa;
    return CB_OK;
}

/* Regularised signed square root of a land pressure drop, and its derivative. */
static double g_orf(double d, double dl, double *dg)
{
    double s = d * d + dl * dl;
    double q = sqrt(sqrt(s)); /* s^(1/4) */
    *dg = (0.5 * d * d + dl * dl) / (s * q);
    return d / q;
}

/* Valve flow into a chamber at pressure pc. `pos` is the spool opening that connects it to
 * supply, `neg` the one connecting it to tank (both >= 0). Returns Q and dQ/dpc. */
static double land_flow(const hyd_actuator_t *a, double pos, double neg, double pc, double *dq)
{
    const hyd_params_t *p = &a->p;
    double d1 = 0.0, d2 = 0.0, g1 = 0.0, g2 = 0.0; /* only the open land is evaluated */
    if (pos > 0.0) {
        g1 = g_orf(p->supply_Pa - pc, p->dp_laminar_Pa, &d1);
    }
    if (neg > 0.0) {
        g2 = g_orf(pc - p->tank_Pa, p->dp_laminar_Pa, &d2);
    }
    double cl = p->leakage_m3_s_Pa;
    *dq = -a->kv * (pos * d1 + neg * d2) - 2.0 * cl;
    return a->kv * (pos * g1 - neg * g2) + cl * (p->supply_Pa - pc) - cl * (pc - p->tank_Pa);
}

/* Backward Euler on dp/dt = k (Q(p) + qext): p' - p - h k (Q(p') + qext) = 0. */
static double chamber_step(const hyd_actuator_t *a, double p0, double h, double k, double pos,
                           double neg, double qext)
{
    double pc = p0;
    for (int it = 0; it < 12; ++it) {
        double dq;
        double q = land_flow(a, pos, neg, pc, &dq);
        double f = pc - p0 - h * k * (q + qext);
        double df = 1.0 - h * k * dq; /* >= 1 */
        double step = f / df;
        pc -= step;
        if (fabs(step) < 1.0) { /* 1 Pa: 1e-7 of the supply */
            break;
        }
    }
    return pc < a->p.p_min_Pa ? a->p.p_min_Pa : pc;
}

cb_status_t hyd_step(hyd_actuator_t *a, double dt_s, double valve_current_A, double q_rad,
                     double dq_rad_s, hyd_output_t *out)
{
    if (a == NULL || out == NULL) {
        return CB_ERR_ARG;
    }
    memset(out, 0, sizeof(*out));
    if (!isfinite(dt_s) || !isfinite(valve_current_A) || !isfinite(q_rad) || !isfinite(dq_rad_s)) {
        return CB_ERR_NAN;
    }
    if (!(dt_s > 0.0) || dt_s > 0.1) {
        return CB_ERR_RANGE;
    }
    const hyd_params_t *p = &a->p;
    double L0, r0;
    geometry(p->axis, p->parent_pin_m, p->child_pin_m, q_rad, &L0, &r0);
    const double v = r0 * dq_rad_s; /* rod velocity, held over the step */
    const double u = valve_current_A / p->rated_current_A;
    const int n = (int)ceil(dt_s / p->max_substep_s - 1e-9);
    const double h = dt_s / n;
    const double w = 2.0 * HYD_PI * p->spool_bandwidth_hz;
    const double den = 1.0 + 2.0 * p->spool_damping * w * h + w * w * h * h;
    /* spool, underdamped case: exact transition over h for the held current,
     * (x - u, v)' = Phi (x - u, v) with Phi = exp(A h), A = [0 1; -w^2 -2 zeta w] */
    const int exact = p->spool_damping < 1.0;
    double *phi = a->phi;
    if (exact && h != a->phi_h) { /* cached per sub-step length */
        a->phi_h = h;
        double sg = p->spool_damping * w, wd = w * sqrt(1.0 - p->spool_damping * p->spool_damping);
        double e = exp(-sg * h), c = cos(wd * h), sn = sin(wd * h);
        phi[0] = e * (c + sg / wd * sn);
        phi[1] = e * sn / wd;
        phi[2] = -e * w * w / wd * sn;
        phi[3] = e * (c - sg / wd * sn);
    }
    double va = 0, vb = 0, xp = 0;
    for (int k = 1; k <= n; ++k) {
        if (a->spool_frozen) { /* stuck spool (fault injection): no motion, whatever the current */
            a->spool_v = 0.0;
        } else if (exact) {
            double dx = a->spool - u, v0 = a->spool_v;
            a->spool = u + phi[0] * dx + phi[1] * v0;
            a->spool_v = phi[2] * dx + phi[3] * v0;
        } else { /* (over)damped: backward Euler of the 2nd-order lag */
            a->spool_v = (a->spool_v + h * w * w * (u - a->spool)) / den;
            a->spool += h * a->spool_v;
        }
        if (a->spool > p->spool_max) {
            a->spool = p->spool_max;
            a->spool_v = 0.0;
        } else if (a->spool < -p->spool_max) {
            a->spool = -p->spool_max;
            a->spool_v = 0.0;
        }
        const double xs = a->spool;
        const double pos = xs > 0.0 ? xs : 0.0, neg = xs < 0.0 ? -xs : 0.0;
        /* chambers at the end of the sub-step (piston moving with the joint) */
        chamber_volumes(p, L0 + v * (k * h), &va, &vb, &xp);
        a->p_a = chamber_step(a, a->p_a, h, p->bulk_modulus_Pa / va, pos, neg, -p->area_a_m2 * v);
        a->p_b = chamber_step(a, a->p_b, h, p->bulk_modulus_Pa / vb, neg, pos, p->area_b_m2 * v);
    }
    const double xs = a->spool;
    const double pos = xs > 0.0 ? xs : 0.0, neg = xs < 0.0 ? -xs : 0.0;
    double dq;
    out->flow_a_m3_s = land_flow(a, pos, neg, a->p_a, &dq);
    out->flow_b_m3_s = land_flow(a, neg, pos, a->p_b, &dq);
    out->hyd_force_N = a->p_a * p->area_a_m2 - a->p_b * p->area_b_m2;
    out->friction_N = p->viscous_N_s_m * v + p->coulomb_N * tanh(v / p->coulomb_v_eps_m_s);
    out->rod_force_N = out->hyd_force_N - out->friction_N;
    out->tau_Nm = r0 * out->rod_force_N;
    /* the sensor at the same angle as the torque (L2/L3 kinematics of the joint) */
    out->sensor_force_N = out->rod_force_N * hyd_params_sensor_gain(p, q_rad);
    out->p_a_Pa = a->p_a;
    out->p_b_Pa = a->p_b;
    out->spool = xs;
    out->rod_length_m = L0 + v * dt_s;
    out->piston_pos_m = xp;
    out->rod_vel_m_s = v;
    out->moment_arm_m = r0;
    return CB_OK;
}
