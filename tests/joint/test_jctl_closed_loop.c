/**
 * @file test_jctl_closed_loop.c
 * @brief Closed loop of the joint image (float) against the emulator's actuator model (cbhyd,
 *        double) on a 1-DoF joint inertia (tests/joint/jl_plant.c), issue 5:
 *   - blocked joint torque step: 10-90 % rise time at three angles spanning the range within
 *     +-15 % of their mean, for every joint (the paper's flat actuator response);
 *   - -3 dB closed-loop torque bandwidth per actuator type >= 30 Hz (printed);
 *   - 5 Hz sinusoidal torque (10 % of the effort limit) tracked while the environment (a
 *     spring-damper to an anchor swinging over 30 % of the range at 0.5 Hz) moves the joint:
 *     RMS error <= 5 % of the amplitude;
 *   - position and velocity modes converge; light links stay stable under torque control;
 *   - non-collocated force sensors (paper §IV-A L2/L3; load pins on the leg pitch joints): the
 *     static torque error at five angles and the 5 Hz tracking error with L2/L3 against a
 *     controller that ignores them (sensor reading taken as the rod force), which must be
 *     measurably worse; the sensor reading at steady state equals the L2 set-point; the
 *     torque bandwidth where the pin reads least stays within 15 % of mid range.
 * The torque checked is the true one applied to the joint (hyd_output_t.tau_Nm, exact
 * geometry), not the controller's own estimate. The WBC command is refreshed at 1 kHz.
 */
#include "cb_test.h"
#include "jl_plant.h"

#define DT CB_JOINT_DT_S

/* torque the WBC would send now (NAN: keep the current command) */
static double (*g_tau_fn)(double t_s) = NULL;

/* run ticks; the command is refreshed (new timestamp, new torque) at the WBC rate only */
static void run(jl_plant_t *pl, int ticks)
{
    for (int k = 0; k < ticks; ++k) {
        if ((pl->t_us / CB_JOINT_PERIOD_US) % CB_WBC_DIVISOR == 0) {
            pl->cmd.t_us = pl->t_us;
            if (g_tau_fn != NULL) {
                pl->cmd.tau_des_Nm = (float)g_tau_fn(pl->t_us * 1e-6);
            }
        }
        jl_tick(pl);
    }
}

static double q_at(int j, double frac)
{
    return cb_joints[j].lower_rad + frac * (cb_joints[j].upper_rad - cb_joints[j].lower_rad);
}

/* torque step size: 20 % of the force capacity at the smallest moment arm of the three angles */
static double step_torque(int j)
{
    hyd_params_t p;
    hyd_params_default(j, &p);
    double rmin = INFINITY;
    for (int a = 0; a < 3; ++a) {
        rmin = fmin(rmin, hyd_moment_arm_m(j, q_at(j, 0.1 + 0.4 * a)));
    }
    return 0.2 * p.supply_Pa * p.area_a_m2 * rmin;
}

static double rise_time(int j, double q, double tau_step)
{
    jl_plant_t pl;
    assert_int_equal(jl_init(&pl, j, q, 1.0, NULL), 0);
    pl.blocked = 1;
    jl_command(&pl, JCTL_MODE_TORQUE, 0.0, q, 0.0);
    run(&pl, 500);
    double y0 = pl.ho.tau_Nm, yp = 0, t10 = -1, t90 = -1;
    jl_command(&pl, JCTL_MODE_TORQUE, tau_step, q, 0.0);
    for (int k = 0; k < 250 && t90 < 0; ++k) {
        run(&pl, 1);
        double y = (pl.ho.tau_Nm - y0) / tau_step;
        if (t10 < 0 && y >= 0.1) {
            t10 = (k - 1 + (0.1 - yp) / (y - yp)) * DT;
        }
        if (t90 < 0 && y >= 0.9) {
            t90 = (k - 1 + (0.9 - yp) / (y - yp)) * DT;
        }
        yp = y;
    }
    assert_true(t10 >= 0 && t90 > t10);
    return t90 - t10;
}

static void test_blocked_step_rise_time_is_flat_over_the_range(void **state)
{
    (void)state;
    double worst = 0;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        double tau = step_torque(j), tr[3], mean = 0;
        for (int a = 0; a < 3; ++a) {
            tr[a] = rise_time(j, q_at(j, 0.1 + 0.4 * a), tau);
            mean += tr[a] / 3;
        }
        for (int a = 0; a < 3; ++a) {
            double dev = fabs(tr[a] / mean - 1);
            worst = fmax(worst, dev);
            if (dev > 0.15) {
                fail_msg(
                    "%s: rise times %.2f %.2f %.2f ms differ by more than 15 %% from their mean",
                    cb_joints[j].name, 1e3 * tr[0], 1e3 * tr[1], 1e3 * tr[2]);
            }
        }
        if (j == CB_J_R_KNEE || j == CB_J_R_HIP_ROT || j == CB_J_R_ELBOW ||
            j == CB_J_R_WRIST_FLEX) {
            print_message(
                "%-14s step %.1f N m: rise %.2f / %.2f / %.2f ms at 10/50/90 %% of range\n",
                cb_joints[j].name, tau, 1e3 * tr[0], 1e3 * tr[1], 1e3 * tr[2]);
        }
    }
    print_message("largest deviation from the per-joint mean rise time: %.1f %%\n", 100 * worst);
}

/* blocked-joint closed-loop torque gain at f_hz */
static double g_bw_frac = 0.5; /* where in the range the bandwidth is measured */
static double torque_gain(int j, double f_hz)
{
    jl_plant_t pl;
    double q = q_at(j, g_bw_frac), amp = 0.5 * step_torque(j);
    assert_int_equal(jl_init(&pl, j, q, 1.0, NULL), 0);
    pl.blocked = 1;
    jl_command(&pl, JCTL_MODE_TORQUE, 0.0, q, 0.0);
    run(&pl, 250);
    double w = 2 * M_PI * f_hz, sc = 0, ss = 0, mean = 0;
    int settle = (int)ceil(0.03 / DT), n = (int)lround(ceil(6.0 / f_hz / DT));
    double t = 0;
    for (int k = 0; k < settle + n; ++k) {
        pl.cmd.tau_des_Nm = (float)(amp * sin(w * t));
        run(&pl, 1);
        t += DT;
        if (k >= settle) {
            sc += pl.ho.tau_Nm * cos(w * (t - DT));
            ss += pl.ho.tau_Nm * sin(w * (t - DT));
            mean += pl.ho.tau_Nm;
        }
    }
    (void)mean;
    return 2.0 * sqrt(sc * sc + ss * ss) / n / amp;
}

static double bandwidth_hz(int j)
{
    /* coarse sweep from above: the first frequency (going down) with gain >= 1/sqrt 2 */
    double hi = 400.0, lo = hi;
    while (lo > 5.0 && torque_gain(j, lo) < M_SQRT1_2) {
        hi = lo;
        lo /= 1.25;
    }
    for (int it = 0; it < 8; ++it) {
        double mid = sqrt(lo * hi);
        if (torque_gain(j, mid) >= M_SQRT1_2) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return sqrt(lo * hi);
}

static void test_torque_bandwidth_per_actuator_type(void **state)
{
    (void)state;
    const int joints[] = {CB_J_R_KNEE, CB_J_R_HIP_ROT, CB_J_R_ELBOW, CB_J_R_WRIST_FLEX};
    const char *type[] = {"32 mm (hip/knee/ankle flex/torso)", "25 mm (hip rot/ankle/torso rot)",
                          "20 mm (shoulder/elbow)", "16 mm (wrist/neck)"};
    for (int k = 0; k < 4; ++k) {
        double bw = bandwidth_hz(joints[k]);
        print_message("torque bandwidth (-3 dB, blocked, mid range) %-34s %-14s %.1f Hz\n", type[k],
                      cb_joints[joints[k]].name, bw);
        assert_true(bw >= 30.0);
    }
}

/* 5 Hz torque while the environment (spring to a moving anchor) swings the joint */
static double g_amp, g_ft;
static double tau_sine(double t_s)
{
    return g_amp * sin(2 * M_PI * g_ft * t_s);
}

static double tracking_rms_cfg(int j, double *q_span, double *v_max, const jctl_config_t *cfg)
{
    jl_plant_t pl;
    double I = jl_subtree_inertia(j);
    double q0 = q_at(j, 0.5), range = cb_joints[j].upper_rad - cb_joints[j].lower_rad;
    double qa = 0.15 * range;
    g_amp = 0.1 * cb_joints[j].effort_Nm;
    g_ft = 5.0;
    assert_int_equal(jl_init(&pl, j, q0, I, cfg), 0);
    /* environment stiff enough that it, not the 5 Hz torque, sets the motion (a limb moved
     * by the body or by a person): the 5 Hz torque alone would move it 2 % of qa */
    pl.k_env = 50.0 * g_amp / qa;
    pl.c_env = 2.0 * 0.7 * sqrt(pl.k_env * I);
    jl_command(&pl, JCTL_MODE_TORQUE, 0.0, q0, 0.0);
    double se = 0, qmin = q0, qmax = q0, vmax = 0;
    int n = 0;
    const double fm = 0.5;
    g_tau_fn = tau_sine;
    for (int k = 0; k < (int)(1.6 / DT); ++k) {
        double t = pl.t_us * 1e-6; /* time of this tick */
        pl.q_anchor = q0 + qa * sin(2 * M_PI * fm * t);
        run(&pl, 1);
        if (k * DT >= 0.4) {
            /* true joint torque applied over [t, t + DT] vs the continuous reference */
            double e = pl.ho.tau_Nm - tau_sine(t);
            se += e * e;
            ++n;
            qmin = fmin(qmin, pl.q);
            qmax = fmax(qmax, pl.q);
            vmax = fmax(vmax, fabs(pl.dq));
        }
    }
    g_tau_fn = NULL;
    *q_span = qmax - qmin;
    *v_max = vmax;
    return sqrt(se / n) / g_amp;
}

static double tracking_rms(int j, double *q_span, double *v_max)
{
    return tracking_rms_cfg(j, q_span, v_max, NULL);
}

static void test_sinusoidal_torque_tracking_while_moving(void **state)
{
    (void)state;
    double worst = 0;
    int worst_j = 0;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        double span, vmax;
        double rms = tracking_rms(j, &span, &vmax);
        if (rms > worst) {
            worst = rms;
            worst_j = j;
        }
        if (j == CB_J_R_KNEE || j == CB_J_R_HIP_ROT || j == CB_J_R_ELBOW ||
            j == CB_J_R_WRIST_FLEX || j == CB_J_R_HIP_FLEX || j == CB_J_NECK_ROT ||
            j == CB_J_R_ANKLE_FLEX) {
            print_message("%-14s 5 Hz tracking while moving (%.2f rad span, %.2f rad/s peak): RMS "
                          "error %.2f %%\n",
                          cb_joints[j].name, span, vmax, 100 * rms);
        }
        assert_true(span > 0.1 * (cb_joints[j].upper_rad - cb_joints[j].lower_rad));
        if (!(rms <= 0.05)) {
            fail_msg("%s: RMS tracking error %.2f %% > 5 %%", cb_joints[j].name, 100 * rms);
        }
    }
    print_message("worst 5 Hz tracking RMS error over the 34 joints: %.2f %% (%s)\n", 100 * worst,
                  cb_joints[worst_j].name);
}

static void test_position_and_velocity_modes_converge(void **state)
{
    (void)state;
    const int joints[] = {CB_J_R_KNEE, CB_J_R_HIP_ROT, CB_J_R_ELBOW, CB_J_R_WRIST_FLEX,
                          CB_J_NECK_FLEX};
    for (size_t k = 0; k < sizeof joints / sizeof joints[0]; ++k) {
        int j = joints[k];
        jl_plant_t pl;
        double q0 = q_at(j, 0.3), q1 = q_at(j, 0.6);
        assert_int_equal(jl_init(&pl, j, q0, jl_subtree_inertia(j), NULL), 0);
        jl_command(&pl, JCTL_MODE_POSITION, 0.0, q1, 0.0);
        run(&pl, (int)(1.5 / DT));
        assert_near(pl.q, q1, 0.01);
        assert_near(pl.dq, 0.0, 0.05);
        jl_command(&pl, JCTL_MODE_VELOCITY, 0.0, q1, -0.3);
        run(&pl, (int)(0.55 / DT)); /* damping-only servo: time constant I / kd, 0.12 s neck */
        double v = 0, vf = 0;
        const int n = (int)(0.05 / DT);
        for (int i = 0; i < n; ++i) {
            run(&pl, 1);
            v += pl.dq / n;
            vf += pl.jo.dq_rad_s / n;
        }
        assert_near(v, -0.3, 0.02);
        assert_near(vf, -0.3, 0.02);
    }
}

static void test_light_links_stable_under_torque_control(void **state)
{
    (void)state;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        jl_plant_t pl;
        double q0 = q_at(j, 0.5);
        assert_int_equal(jl_init(&pl, j, q0, 0.25 * jl_subtree_inertia(j), NULL), 0);
        pl.dq = 0.3;
        pl.k_env = 0.0;
        pl.c_env = 0.0;
        jl_command(&pl, JCTL_MODE_TORQUE, 0.0, q0, 0.0);
        double tmax_late = 0;
        for (int k = 0; k < 1500; ++k) {
            run(&pl, 1);
            assert_true(isfinite(pl.q));
            if (k >= 1000) {
                tmax_late = fmax(tmax_late, fabs(pl.ho.tau_Nm));
            }
        }
        /* zero torque commanded: the residual torque stays small (no limit cycle) */
        if (!(tmax_late < 0.02 * cb_joints[j].effort_Nm)) {
            fail_msg("%s: |tau| up to %.3g N m with zero torque commanded", cb_joints[j].name,
                     tmax_late);
        }
    }
}

/* Blocked joint at angle q, constant torque tau: true torque after settling (relative error),
 * and the sensor reading vs the controller's L2 set-point (relative). */
static double static_torque_error(int j, double q, double tau, int sensor_comp, double *l2_err)
{
    jctl_config_t cfg;
    assert_int_equal(jctl_config_default(&cfg, j), CB_OK);
    cfg.sensor_comp = (float)sensor_comp;
    jl_plant_t pl;
    assert_int_equal(jl_init(&pl, j, q, 1.0, &cfg), 0);
    pl.blocked = 1;
    jl_command(&pl, JCTL_MODE_TORQUE, tau, q, 0.0);
    run(&pl, (int)(0.3 / DT));
    double e = 0.0, s = 0.0, sd = 0.0;
    const int n = 250;
    for (int k = 0; k < n; ++k) {
        run(&pl, 1);
        e += pl.ho.tau_Nm / n;
        s += pl.ho.sensor_force_N / n;
        sd += pl.jo.sensor_des_N / n;
    }
    *l2_err = fabs(s / sd - 1.0);
    return fabs(e / tau - 1.0);
}

static void test_non_collocated_sensor_l2_l3_vs_ignoring_them(void **state)
{
    (void)state;
    const int joints[] = {CB_J_R_HIP_FLEX, CB_J_R_KNEE, CB_J_R_ANKLE_FLEX, CB_J_L_KNEE};
    const double fr[] = {0.05, 0.25, 0.5, 0.75, 0.95};
    double worst_on = 0.0, worst_off = 0.0, worst_l2 = 0.0;
    for (size_t a = 0; a < sizeof joints / sizeof joints[0]; ++a) {
        int j = joints[a];
        assert_true(cb_joint_hw[j].sensor != CB_SENSOR_ROD_LOAD_CELL);
        double tau = 0.5 * step_torque(j), on[5], off[5], l2;
        for (int k = 0; k < 5; ++k) {
            double q = q_at(j, fr[k]);
            on[k] = static_torque_error(j, q, tau, 1, &l2);
            worst_l2 = fmax(worst_l2, l2);
            off[k] = static_torque_error(j, q, tau, 0, &l2);
            worst_on = fmax(worst_on, on[k]);
            worst_off = fmax(worst_off, off[k]);
            /* with L2/L3 the static torque is right to the fit tolerance at every angle */
            if (!(on[k] <= 0.005)) {
                fail_msg("%s q=%.2f: static torque error %.2f %% with L2/L3", cb_joints[j].name, q,
                         100 * on[k]);
            }
            /* ignoring them, the error is 1/g - 1 (the sensor under-reads the rod force) */
            double g = hyd_sensor_gain(j, q);
            assert_true(fabs(off[k] - (1.0 / g - 1.0)) <= 0.005 + 0.01 * (1.0 / g - 1.0));
        }
        print_message("%-13s static torque error at 5/25/50/75/95 %% of range: with L2/L3 "
                      "%.2f/%.2f/%.2f/%.2f/%.2f %%, ignoring them %.1f/%.1f/%.1f/%.1f/%.1f %%\n",
                      cb_joints[j].name, 100 * on[0], 100 * on[1], 100 * on[2], 100 * on[3],
                      100 * on[4], 100 * off[0], 100 * off[1], 100 * off[2], 100 * off[3],
                      100 * off[4]);
    }
    print_message("worst static torque error: with L2/L3 %.2f %%, ignoring them %.1f %%; sensor "
                  "reading vs L2 set-point within %.2f %%\n",
                  100 * worst_on, 100 * worst_off, 100 * worst_l2);
    assert_true(worst_l2 <= 0.005);
    assert_true(worst_off >= 0.2 && worst_off >= 10.0 * worst_on);

    /* torque bandwidth where the load pin reads least (5 % of the range) vs mid range */
    for (size_t a = 0; a < 2; ++a) {
        int j = joints[a];
        double bw_mid = bandwidth_hz(j);
        g_bw_frac = 0.05;
        double bw_end = bandwidth_hz(j);
        g_bw_frac = 0.5;
        print_message("%-13s torque bandwidth (-3 dB, blocked): %.1f Hz at mid range (g = %.2f), "
                      "%.1f Hz at 5 %% of range (g = %.2f)\n",
                      cb_joints[j].name, bw_mid, hyd_sensor_gain(j, q_at(j, 0.5)), bw_end,
                      hyd_sensor_gain(j, q_at(j, 0.05)));
        assert_true(bw_end >= 30.0 && fabs(bw_end / bw_mid - 1.0) <= 0.15);
    }

    /* 5 Hz tracking while moving (the swing covers the middle 30 % of the range) */
    jctl_config_t off_cfg;
    for (size_t a = 0; a < 3; ++a) {
        int j = joints[a];
        double span, vmax;
        double rms_on = tracking_rms(j, &span, &vmax);
        assert_int_equal(jctl_config_default(&off_cfg, j), CB_OK);
        off_cfg.sensor_comp = 0.0f;
        double rms_off = tracking_rms_cfg(j, &span, &vmax, &off_cfg);
        print_message("%-13s 5 Hz tracking RMS error: with L2/L3 %.2f %%, ignoring them %.2f %%\n",
                      cb_joints[j].name, 100 * rms_on, 100 * rms_off);
        assert_true(rms_off > 1.25 * rms_on);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_blocked_step_rise_time_is_flat_over_the_range),
        cmocka_unit_test(test_torque_bandwidth_per_actuator_type),
        cmocka_unit_test(test_sinusoidal_torque_tracking_while_moving),
        cmocka_unit_test(test_position_and_velocity_modes_converge),
        cmocka_unit_test(test_light_links_stable_under_torque_control),
        cmocka_unit_test(test_non_collocated_sensor_l2_l3_vs_ignoring_them),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
