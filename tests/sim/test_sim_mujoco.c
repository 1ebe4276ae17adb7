/* The MuJoCo backend (hil/sim/cbsim_mj.c, docs/cross_sim.md) through the same API and the same
 * checks as test_sim_run.c runs on ODE: bitwise determinism (also two interleaved instances),
 * standing 2 s with the stand-in PD, Newton's law for the whole body against the reported
 * contact and external forces; plus the MuJoCo-specific: engine selection is validated, the
 * contact calibration (static sink), and the hydraulics with a supply fault. */
#include <math.h>
#include <string.h>

#include "cb_test.h"

#include "cbsim.h"
#include "cbsim_mj.h"
#include "cbsim_standin.h"

static uint64_t fnv1a(uint64_t h, const void *data, size_t n)
{
    const unsigned char *b = data;
    for (size_t i = 0; i < n; ++i) {
        h = (h ^ b[i]) * 0x100000001b3ULL;
    }
    return h;
}

static void busy_config(cbsim_config_t *cfg, uint64_t seed)
{
    cbsim_config_default(cfg);
    cfg->engine = CBSIM_ENGINE_MUJOCO;
    cfg->seed = seed;
    cfg->sensors.gyro_noise_rad_s = 0.01;
    cfg->sensors.acc_noise_m_s2 = 0.05;
    cfg->sensors.load_cell_noise_N = 1.0;
    cfg->n_pushes = 1;
    cfg->pushes[0] = (cbsim_push_t){.link = CB_L_CHEST,
                                    .point_l = {0, 0, 0.2},
                                    .force_w = {-60, 20, 0},
                                    .t_start_s = 0.05,
                                    .duration_s = 0.1,
                                    .profile = CBSIM_PROFILE_HALF_SINE};
    cfg->n_hands = 1;
    cfg->hands[0] = (cbsim_hand_t){.link = CB_L_R_HAND,
                                   .point_l = {0, 0, -0.08},
                                   .center_is_relative = 1,
                                   .amplitude_w = {0, 0, 0.05},
                                   .freq_hz = 2.0,
                                   .stiffness_N_m = 300,
                                   .damping_N_s_m = 20,
                                   .t_start_s = 0.0,
                                   .t_stop_s = 1.0};
}

typedef struct {
    cbsim_t sim;
    cbsim_pd_t pd;
    cbsim_sensors_t s;
    cbsim_truth_t t;
    uint64_t h_sens, h_truth;
} runner_t;

static void runner_init(runner_t *r, const cbsim_config_t *cfg)
{
    memset(r, 0, sizeof *r);
    assert_int_equal(cbsim_init(&r->sim, cfg), CB_OK);
    cbsim_pd_init(&r->pd, cfg->q0_rad);
    cbsim_observe(&r->sim, &r->s, &r->t);
    r->h_sens = r->h_truth = 0xcbf29ce484222325ULL;
}

static void runner_step(runner_t *r)
{
    cbsim_actuation_t in;
    memset(&in, 0, sizeof in);
    cbsim_pd_torque(&r->pd, r->s.q_rad, r->t.dq_rad_s, in.tau_Nm);
    assert_int_equal(cbsim_step(&r->sim, &in, &r->s, &r->t), CB_OK);
    r->h_sens = fnv1a(r->h_sens, &r->s, sizeof r->s);
    r->h_truth = fnv1a(r->h_truth, &r->t, sizeof r->t);
}

#define DET_STEPS 1500

static void test_determinism_identical_bytes(void **state)
{
    (void)state;
    static runner_t a, b, c, d;
    cbsim_config_t cfg;
    busy_config(&cfg, 7);
    runner_init(&a, &cfg);
    for (int i = 0; i < DET_STEPS; ++i) {
        runner_step(&a);
    }
    cbsim_destroy(&a.sim);
    /* second run, alone */
    runner_init(&b, &cfg);
    for (int i = 0; i < DET_STEPS; ++i) {
        runner_step(&b);
    }
    cbsim_destroy(&b.sim);
    assert_true(a.h_sens == b.h_sens);
    assert_true(a.h_truth == b.h_truth);
    assert_memory_equal(&a.t, &b.t, sizeof a.t);
    /* two instances stepped alternately in one process still reproduce the solo run */
    runner_init(&c, &cfg);
    runner_init(&d, &cfg);
    for (int i = 0; i < DET_STEPS; ++i) {
        runner_step(&c);
        runner_step(&d);
    }
    cbsim_destroy(&c.sim);
    cbsim_destroy(&d.sim);
    assert_true(c.h_truth == a.h_truth && d.h_truth == a.h_truth);
    assert_true(c.h_sens == a.h_sens && d.h_sens == a.h_sens);
    /* and a different seed gives different sensor noise */
    busy_config(&cfg, 8);
    runner_init(&c, &cfg);
    for (int i = 0; i < 10; ++i) {
        runner_step(&c);
    }
    cbsim_destroy(&c.sim);
    assert_true(memcmp(&c.s.gyro_b, &a.s.gyro_b, sizeof a.s.gyro_b) != 0);
}

/* The stand-in PD (ideal torques) keeps the robot standing for 2 s on flat ground. */
static void test_stands_two_seconds(void **state)
{
    (void)state;
    static runner_t r;
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cfg.engine = CBSIM_ENGINE_MUJOCO;
    runner_init(&r, &cfg);
    double z0 = r.t.base_pos_w[2], fz_mean = 0.0, drift = 0.0;
    const int n = (int)(2.0 / CB_JOINT_DT_S), tail = (int)(0.5 / CB_JOINT_DT_S);
    for (int i = 0; i < n; ++i) {
        runner_step(&r);
        assert_false(r.t.fallen);
        assert_near(r.t.base_pos_w[2], z0, 0.01);
        drift = fmax(drift, r.t.max_joint_error_m);
        if (i >= n - tail) {
            fz_mean += r.t.total_contact_force_w[2] / tail;
        }
        /* CoP inside the union of the two soles (feet at x ~ 0, y = +-0.09) */
        assert_true(fabs(r.t.cop_w[0]) < 0.135 && fabs(r.t.cop_w[1]) < 0.15);
        assert_true(r.t.sole_in_contact[0] && r.t.sole_in_contact[1]);
    }
    assert_rel_near(fz_mean, CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2, 0.01, 0.0);
    assert_true(drift == 0.0); /* generalized coordinates */
    for (int k = 0; k < CB_N_CONTACTS; ++k) {
        assert_true(r.t.corner_normal_force_N[k] > 0.0); /* flat feet: all 8 corners loaded */
    }
    /* accelerometer at (near) rest reads about +g */
    assert_near(r.s.acc_b[2], CB_GRAVITY_M_S2, 0.5);
    cbsim_destroy(&r.sim);
}

/* Newton for the whole body, every step: M dv_com = h (F_contact + F_ext) + M g h. Joint
 * forces are internal, so this checks the reported contact and push/hand forces against the
 * motion MuJoCo produced. */
static void test_momentum_balance_with_reported_forces(void **state)
{
    (void)state;
    static runner_t r;
    cbsim_config_t cfg;
    busy_config(&cfg, 3);
    cfg.pushes[0].force_w[0] = -150.0;
    runner_init(&r, &cfg);
    const double M = CB_TOTAL_MASS_KG, h = CB_JOINT_DT_S;
    double worst = 0.0, max_ext = 0.0;
    for (int i = 0; i < 1500; ++i) {
        double v0[3];
        memcpy(v0, r.t.com_vel_w, sizeof v0);
        runner_step(&r);
        for (int k = 0; k < 3; ++k) {
            double lhs = M * (r.t.com_vel_w[k] - v0[k]);
            double rhs = h * (r.t.total_contact_force_w[k] + r.t.ext_force_w[k] -
                              (k == 2 ? M * CB_GRAVITY_M_S2 : 0.0));
            worst = fmax(worst, fabs(lhs - rhs));
        }
        max_ext = fmax(max_ext, fabs(r.t.ext_force_w[0]));
    }
    /* 1e-5 N s per step against impulses of ~0.18 N s (weight). Not round-off as on ODE: in
     * generalized coordinates Newton holds with the momentum map at the start of the step,
     * the truth's CoM velocity uses the one at its end (an O(h^2) difference, ~2.5e-6 N s);
     * a wrong sign, frame or missing contact would be O(0.1 N s). */
    print_message("momentum balance: worst residual %.3g N s/step\n", worst);
    assert_true(worst < 1e-5);
    assert_true(max_ext > 100.0); /* the push did act */
    cbsim_destroy(&r.sim);
}

/* Hung: the fixture carries the weight at rest; gyro noise has the configured statistics. */
/* Bad MuJoCo settings are refused with nothing built; an unknown engine too. */
static void test_config_validation(void **state)
{
    (void)state;
    cbsim_config_t cfg;
    cbsim_t sim;
    cbsim_config_default(&cfg);
    cfg.engine = (cbsim_engine_t)7;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_ERR_ARG);
    cbsim_config_default(&cfg);
    cfg.engine = CBSIM_ENGINE_MUJOCO;
    cfg.mujoco.impedance = 1.5;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_ERR_RANGE);
    assert_null(sim.mj);
    cfg.mujoco.impedance = 0.9;
    cfg.mujoco.iterations = 0;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_ERR_RANGE);
    cbsim_config_default(&cfg);
    cfg.engine = CBSIM_ENGINE_MUJOCO;
    cfg.mujoco.ground_mix = 1; /* session 5's mixing exists for the time-constant contact only */
    assert_int_equal(cbsim_init(&sim, &cfg), CB_ERR_RANGE);
    cfg.mujoco.ground_mix = 0;
    cfg.mujoco.contact_model = 2;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_ERR_RANGE);
    cfg.mujoco.contact_model = CBSIM_MJ_CONTACT_SPRING;
    cfg.mujoco.impratio = 0.0;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_ERR_RANGE);
    cfg.mujoco.impratio = 1.0;
    cfg.mujoco.noslip_iterations = -1;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_ERR_RANGE);
    assert_null(sim.mj);
    cbsim_destroy(&sim); /* safe after a refused init */
}

/* The contact against CB's soles (docs/cross_sim.md "Contact"). Standing still under the
 * stand-in PD, all 8 corners in contact:
 * - the default spring contact is ODE's corner spring in N/m: every corner's normal force is
 *   k x its depth within 3 % (the corners hardly move: the damper adds < 1 %), and the mean
 *   depth is ODE's static sink g M / (8 k) = 0.57 mm within 10 % whatever the impedance d
 *   (0.1, 0.5, 0.9: d only weights the contact's rigid, acceleration-level part);
 * - the session-5 time-constant contact (solref from the frequency on M/8) sinks deeper the
 *   lower d, and its force per depth is not k: it depends on d and on the foot's inertia. */
static void stand_still(runner_t *r, cbsim_config_t *cfg, double *mean_depth, double *worst_rel)
{
    runner_init(r, cfg);
    for (int i = 0; i < 2500; ++i) {
        runner_step(r);
    }
    double depth = 0.0, worst = 0.0;
    assert_int_equal(r->t.n_contact_rec, 8);
    for (int k = 0; k < r->t.n_contact_rec; ++k) {
        const cbsim_contact_rec_t *c = &r->t.contacts[k];
        depth += c->depth_m / r->t.n_contact_rec;
        double fz_spring = cfg->contact.stiffness_N_m * c->depth_m;
        double rel = fabs(c->force_w[2] - fz_spring) / fz_spring;
        worst = rel > worst ? rel : worst;
    }
    *mean_depth = depth;
    *worst_rel = worst;
    cbsim_destroy(&r->sim);
}

static void test_static_sink(void **state)
{
    (void)state;
    const double imp[3] = {0.1, 0.5, 0.9};
    double depth_tc[3];
    for (int c = 0; c < 3; ++c) {
        static runner_t r;
        cbsim_config_t cfg;
        double depth, rel, tc, zr, d, sink;
        cbsim_config_default(&cfg);
        cfg.engine = CBSIM_ENGINE_MUJOCO;
        cfg.mujoco.impedance = imp[c];
        cbsim_mj_contact_params(&cfg, &tc, &zr, &d, &sink);
        stand_still(&r, &cfg, &depth, &rel);
        print_message("spring contact, impedance %.2f: mean depth %.4g mm (ODE %.4g mm), corner "
                      "f_z vs k depth: worst %.2g %%\n",
                      imp[c], 1e3 * depth, 1e3 * sink, 100.0 * rel);
        assert_rel_near(depth, sink, 0.10, 0.0);
        assert_true(rel < 0.03);
        cfg.mujoco.contact_model = CBSIM_MJ_CONTACT_TIMECONST;
        stand_still(&r, &cfg, &depth, &rel);
        print_message("time-constant contact (timeconst %.4g s, damping ratio %.3g), impedance "
                      "%.2f: mean depth %.4g mm, corner f_z vs k depth: worst %.2g %%\n",
                      tc, zr, imp[c], 1e3 * depth, 100.0 * rel);
        depth_tc[c] = depth;
    }
    assert_true(depth_tc[0] > depth_tc[1] && depth_tc[1] > 2.0 * depth_tc[2]);
}

/* Valve mode: cbhyd drives the MuJoCo robot (hung, valve stand-in holding the posture), the
 * pressures are physical and the supply-pressure fault applies. */
static void test_valve_mode_and_supply_fault(void **state)
{
    (void)state;
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cfg.engine = CBSIM_ENGINE_MUJOCO;
    cfg.mount = CBSIM_MOUNT_HUNG;
    cfg.actuation = CBSIM_ACT_VALVE;
    cbsim_t sim;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_OK);
    cbsim_valve_servo_t vs;
    cbsim_valve_servo_init(&vs, cfg.q0_rad);
    cbsim_sensors_t s;
    cbsim_truth_t t;
    cbsim_observe(&sim, &s, &t);
    cbsim_actuation_t in;
    memset(&in, 0, sizeof in);
    for (int i = 0; i < 5000; ++i) {
        cbsim_valve_servo_current(&vs, s.q_rad, in.valve_current_A);
        assert_int_equal(cbsim_step(&sim, &in, &s, &t), CB_OK);
        if (i == 2500) {
            assert_int_equal(cbsim_set_supply_Pa(&sim, 15e6), CB_OK);
        }
    }
    assert_true(s.pressures_valid);
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        assert_true(s.p_a_Pa[k] > 0.0 && s.p_a_Pa[k] <= 15e6 + 1.0);
        assert_near(t.q_rad[k], cfg.q0_rad[k], 0.1);
    }
    assert_near(cbsim_supply_Pa(&sim), 15e6, 1e-6);
    /* the fixture carries the weight */
    assert_rel_near(t.hanger_force_w[2], CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2, 0.05, 0.0);
    cbsim_destroy(&sim);
}

/* Terrain on MuJoCo: a 0.1 rad slope (every contact normal is the plane's) and a 3 cm block
 * under the left foot (its contacts are on the block, the right foot's on the ground). */
static void test_slope_and_block(void **state)
{
    (void)state;
    for (int c = 0; c < 2; ++c) {
        static runner_t r;
        cbsim_config_t cfg;
        cbsim_config_default(&cfg);
        cfg.engine = CBSIM_ENGINE_MUJOCO;
        if (c == 0) { /* feet flat on the slope, and the stand-in holds them so */
            cfg.ground.slope_rad = 0.1;
            cfg.adapt_ankles_to_slope = 0;
            cfg.q0_rad[CB_J_R_ANKLE_FLEX] -= 0.1;
            cfg.q0_rad[CB_J_L_ANKLE_FLEX] -= 0.1;
        } else {
            cfg.ground.block_enabled = 1;
            cfg.ground.block_center_w[1] = 0.09;
            cfg.ground.block_center_w[2] = 0.015;
            cfg.ground.block_size_m[0] = 0.4;
            cfg.ground.block_size_m[1] = 0.2;
            cfg.ground.block_size_m[2] = 0.03;
            cfg.q0_rad[CB_J_L_HIP_FLEX] -= 0.129;
            cfg.q0_rad[CB_J_L_KNEE] += 0.258;
            cfg.q0_rad[CB_J_L_ANKLE_FLEX] -= 0.129;
        }
        runner_init(&r, &cfg);
        for (int i = 0; i < 5000; ++i) {
            runner_step(&r);
        }
        print_message("terrain case %d: %d contacts, sole fz %.1f %.1f, total %.1f N\n", c,
                      r.t.n_contacts, r.t.sole_force_w[0][2], r.t.sole_force_w[1][2],
                      r.t.total_contact_force_w[2]);
        assert_false(r.t.fallen);
        assert_rel_near(r.t.total_contact_force_w[2], CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2, 0.03,
                        0.0);
        assert_int_equal(r.t.n_contacts, 8);
        int on_block = 0;
        for (int k = 0; k < r.t.n_contact_rec; ++k) {
            const cbsim_contact_rec_t *q = &r.t.contacts[k];
            assert_true(q->sole >= 0);
            if (c == 0) {
                assert_near(q->normal_w[0], -sin(0.1), 1e-9);
                assert_near(q->normal_w[2], cos(0.1), 1e-9);
            } else {
                assert_int_equal(q->terrain, cb_soles[q->sole].link == CB_L_L_FOOT ? 1 : 0);
                on_block += q->terrain;
            }
        }
        assert_true(c == 0 || on_block >= 3);
        assert_true(r.t.sole_in_contact[0] && r.t.sole_in_contact[1]);
        cbsim_destroy(&r.sim);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_determinism_identical_bytes),
        cmocka_unit_test(test_stands_two_seconds),
        cmocka_unit_test(test_momentum_balance_with_reported_forces),
        cmocka_unit_test(test_config_validation),
        cmocka_unit_test(test_static_sink),
        cmocka_unit_test(test_valve_mode_and_supply_fault),
        cmocka_unit_test(test_slope_and_block),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
