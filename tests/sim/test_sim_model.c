/* cbsim world vs the generated model tables: mass, CoM, posture, joint sign conventions,
 * initial placement. References: the tables (CB_TOTAL_MASS_KG, CB_ZERO_COM_*) and a forward
 * kinematics written here independently of hil/sim (quaternion-free, column form). */
#include <math.h>
#include <string.h>

#include "cb_test.h"

#include "cbsim.h"
#include "cbsim_phys.h"

/* Sum over ODE bodies: total mass and CoM expressed in the pelvis link frame. */
static void ode_mass_com_b(const cbsim_t *sim, double *m_out, double com_b[3])
{
    double m = 0.0, c[3] = {0, 0, 0};
    for (int l = 0; l < CB_N_LINKS; ++l) {
        dMass dm;
        dBodyGetMass(cbsim_phys_body(sim, l), &dm);
        const dReal *x = dBodyGetPosition(cbsim_phys_body(sim, l));
        m += dm.mass;
        for (int i = 0; i < 3; ++i) {
            c[i] += dm.mass * x[i];
        }
    }
    for (int i = 0; i < 3; ++i) {
        c[i] /= m;
    }
    /* pelvis frame: origin = body position - R com_l, axes = body rotation */
    dBodyID b0 = cbsim_phys_body(sim, 0);
    const dReal *R = dBodyGetRotation(b0);
    const dReal *x0 = dBodyGetPosition(b0);
    const double *cl = cb_links[0].com_m;
    double o[3], d[3];
    for (int i = 0; i < 3; ++i) {
        o[i] = x0[i] - (R[4 * i] * cl[0] + R[4 * i + 1] * cl[1] + R[4 * i + 2] * cl[2]);
        d[i] = c[i] - o[i];
    }
    for (int i = 0; i < 3; ++i) {
        com_b[i] = R[i] * d[0] + R[4 + i] * d[1] + R[8 + i] * d[2];
    }
    *m_out = m;
}

static void test_mass_and_zero_com_match_tables(void **state)
{
    (void)state;
    for (int mount = 0; mount < 2; ++mount) {
        cbsim_config_t cfg;
        cbsim_config_default(&cfg);
        memset(cfg.q0_rad, 0, sizeof cfg.q0_rad);
        cfg.mount = mount ? CBSIM_MOUNT_HUNG : CBSIM_MOUNT_STANDING;
        cbsim_t sim;
        assert_int_equal(cbsim_init(&sim, &cfg), CB_OK);
        double m, c[3];
        ode_mass_com_b(&sim, &m, c);
        assert_near(m, CB_TOTAL_MASS_KG, 1e-9);
        assert_near(c[0], CB_ZERO_COM_X_M, 1e-9);
        assert_near(c[1], CB_ZERO_COM_Y_M, 1e-9);
        assert_near(c[2], CB_ZERO_COM_Z_M, 1e-9);
        /* ODE body inertia equals the table inertia (body frame = link frame) */
        for (int l = 0; l < CB_N_LINKS; ++l) {
            dMass dm;
            dBodyGetMass(cbsim_phys_body(&sim, l), &dm);
            const double *I = cb_links[l].inertia_kgm2;
            assert_near(dm.I[0], I[0], 1e-12);
            assert_near(dm.I[5], I[1], 1e-12);
            assert_near(dm.I[10], I[2], 1e-12);
            assert_near(dm.I[1], I[3], 1e-12);
            assert_near(dm.I[2], I[4], 1e-12);
            assert_near(dm.I[6], I[5], 1e-12);
        }
        cbsim_destroy(&sim);
    }
}

/* Independent FK (column-vector rotation matrices built by composing elementary rotations). */
static void rot_axis(const double a[3], double q, double R[3][3])
{
    /* axes are unit x, y or z in this model; general Rodrigues kept for safety */
    double c = cos(q), s = sin(q), K[3][3] = {{0, -a[2], a[1]}, {a[2], 0, -a[0]}, {-a[1], a[0], 0}};
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            double kk = 0.0;
            for (int m = 0; m < 3; ++m) {
                kk += K[i][m] * K[m][j];
            }
            R[i][j] = (i == j) + s * K[i][j] + (1.0 - c) * kk;
        }
    }
}

static void fk_com_b(const double *q, double com_b[3])
{
    double R[CB_N_LINKS][3][3], p[CB_N_LINKS][3];
    memset(R, 0, sizeof R);
    memset(p, 0, sizeof p);
    R[0][0][0] = R[0][1][1] = R[0][2][2] = 1.0;
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        int a = cb_joints[k].parent_link, c = cb_joints[k].child_link;
        double Rq[3][3];
        rot_axis(cb_joints[k].axis, q[k], Rq);
        for (int i = 0; i < 3; ++i) {
            p[c][i] = p[a][i];
            for (int j = 0; j < 3; ++j) {
                p[c][i] += R[a][i][j] * cb_joints[k].origin_m[j];
                R[c][i][j] = 0.0;
                for (int m = 0; m < 3; ++m) {
                    R[c][i][j] += R[a][i][m] * Rq[m][j];
                }
            }
        }
    }
    double m = 0.0;
    memset(com_b, 0, 3 * sizeof(double));
    for (int l = 0; l < CB_N_LINKS; ++l) {
        for (int i = 0; i < 3; ++i) {
            double x = p[l][i];
            for (int j = 0; j < 3; ++j) {
                x += R[l][i][j] * cb_links[l].com_m[j];
            }
            com_b[i] += cb_links[l].mass_kg * x;
        }
        m += cb_links[l].mass_kg;
    }
    for (int i = 0; i < 3; ++i) {
        com_b[i] /= m;
    }
}

static void test_posture_com_and_angles(void **state)
{
    (void)state;
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cfg.mount = CBSIM_MOUNT_HUNG;
    for (int k = 0; k < CB_N_JOINTS; ++k) { /* every joint off zero, inside its limits */
        double lo = cb_joints[k].lower_rad, hi = cb_joints[k].upper_rad;
        cfg.q0_rad[k] = lo + (hi - lo) * (0.2 + 0.6 * (double)((k * 7) % 11) / 10.0);
    }
    cbsim_t sim;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_OK);
    cbsim_truth_t t;
    assert_int_equal(cbsim_observe(&sim, NULL, &t), CB_OK);
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        assert_near(t.q_rad[k], cfg.q0_rad[k], 1e-12);
        assert_near(t.dq_rad_s[k], 0.0, 1e-15);
    }
    double m, c[3], ref[3];
    ode_mass_com_b(&sim, &m, c);
    fk_com_b(cfg.q0_rad, ref);
    for (int i = 0; i < 3; ++i) {
        assert_near(c[i], ref[i], 1e-9);
    }
    /* truth CoM agrees with the ODE bodies too */
    double cw[3];
    for (int i = 0; i < 3; ++i) {
        cw[i] = t.base_pos_w[i];
        for (int j = 0; j < 3; ++j) {
            cw[i] += t.base_R_w[3 * i + j] * c[j];
        }
        assert_near(t.com_w[i], cw[i], 1e-9);
    }
    assert_true(t.max_joint_error_m < 1e-12);
    cbsim_destroy(&sim);
}

/* +tau on a joint accelerates it positively (torque acts on the child about the axis). */
static void test_torque_sign(void **state)
{
    (void)state;
    static const int joints[] = {CB_J_R_KNEE, CB_J_L_HIP_ABD, CB_J_TORSO_ROT, CB_J_R_ELBOW,
                                 CB_J_NECK_FLEX};
    for (size_t i = 0; i < sizeof joints / sizeof joints[0]; ++i) {
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            cbsim_config_t cfg;
            cbsim_config_default(&cfg);
            cfg.mount = CBSIM_MOUNT_HUNG;
            cbsim_t sim;
            assert_int_equal(cbsim_init(&sim, &cfg), CB_OK);
            cbsim_actuation_t in;
            memset(&in, 0, sizeof in);
            in.tau_Nm[joints[i]] = sgn * 20.0;
            cbsim_truth_t t0, t;
            cbsim_observe(&sim, NULL, &t0);
            /* compare with the zero-torque response (gravity acts too) */
            cbsim_t ref;
            assert_int_equal(cbsim_init(&ref, &cfg), CB_OK);
            cbsim_actuation_t zero;
            memset(&zero, 0, sizeof zero);
            cbsim_truth_t tr;
            assert_int_equal(cbsim_step(&sim, &in, NULL, &t), CB_OK);
            assert_int_equal(cbsim_step(&ref, &zero, NULL, &tr), CB_OK);
            double d = t.dq_rad_s[joints[i]] - tr.dq_rad_s[joints[i]];
            assert_true(sgn * d > 0.0);
            assert_near(t.tau_Nm[joints[i]], sgn * 20.0, 0.0);
            cbsim_destroy(&ref);
            cbsim_destroy(&sim);
        }
    }
}

/* Standing placement: both soles flat, all 8 preset corners at the static sink -mg/(8k). */
static void test_standing_placement(void **state)
{
    (void)state;
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cbsim_t sim;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_OK);
    double sink = CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2 / (8.0 * cfg.contact.stiffness_N_m);
    for (int k = 0; k < CB_N_CONTACTS; ++k) {
        int l = cb_contacts[k].link;
        dVector3 w;
        const double *pc = cb_contacts[k].pos_m, *cl = cb_links[l].com_m;
        dBodyGetRelPointPos(cbsim_phys_body(&sim, l), pc[0] - cl[0], pc[1] - cl[1], pc[2] - cl[2],
                            w);
        assert_near(w[2], -sink, 1e-9);
    }
    cbsim_sensors_t s;
    cbsim_observe(&sim, &s, NULL);
    /* at rest the accelerometer reads +g along base z */
    assert_near(s.acc_b[2], CB_GRAVITY_M_S2, 1e-9);
    cbsim_destroy(&sim);
}

/* On a slope the adapted ankles put both soles flat on the plane: all 8 corners at the same
 * vertical sink below z = x tan(slope), and the ground normal is the plane's. */
static void test_slope_placement(void **state)
{
    (void)state;
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    const double sl = 0.1;
    cfg.ground.slope_rad = sl;
    cbsim_t sim;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_OK);
    double sink = CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2 / (8.0 * cfg.contact.stiffness_N_m);
    for (int k = 0; k < CB_N_CONTACTS; ++k) {
        int l = cb_contacts[k].link;
        dVector3 w;
        const double *pc = cb_contacts[k].pos_m, *cl = cb_links[l].com_m;
        dBodyGetRelPointPos(cbsim_phys_body(&sim, l), pc[0] - cl[0], pc[1] - cl[1], pc[2] - cl[2],
                            w);
        assert_near(w[2] - w[0] * tan(sl), -sink, 1e-9);
    }
    cbsim_actuation_t in;
    memset(&in, 0, sizeof in);
    cbsim_truth_t t;
    assert_int_equal(cbsim_step(&sim, &in, NULL, &t), CB_OK);
    assert_int_equal(t.n_contacts, 8);
    for (int c = 0; c < t.n_contact_rec; ++c) {
        assert_near(t.contacts[c].normal_w[0], -sin(sl), 1e-12);
        assert_near(t.contacts[c].normal_w[2], cos(sl), 1e-12);
        assert_true(t.contacts[c].corner >= 0 && t.contacts[c].sole >= 0);
    }
    cbsim_destroy(&sim);
}

static void test_rejects_bad_config(void **state)
{
    (void)state;
    cbsim_config_t cfg;
    cbsim_t sim;
    cbsim_config_default(&cfg);
    assert_int_equal(cbsim_init(NULL, &cfg), CB_ERR_ARG);
    cfg.contact.stiffness_N_m = -1.0;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_ERR_RANGE);
    cbsim_config_default(&cfg);
    cfg.n_pushes = 1;
    cfg.pushes[0].link = CB_N_LINKS;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_ERR_ARG);
    cbsim_config_default(&cfg);
    cfg.q0_rad[3] = NAN;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_ERR_RANGE);
    if (!cbsim_has_hydraulics()) {
        cbsim_config_default(&cfg);
        cfg.actuation = CBSIM_ACT_VALVE;
        assert_int_equal(cbsim_init(&sim, &cfg), CB_ERR_UNSUPPORTED);
    }
    cbsim_destroy(&sim); /* safe after failed init */
}

/* Model error (issue 12): the emulated robot changes, the firmware's tables do not. Zero
 * posture: every link frame is parallel to the pelvis frame, so moving every link CoM by d in
 * its link frame moves the whole-body CoM by exactly d. */
static void test_model_error_changes_the_robot(void **state)
{
    (void)state;
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    memset(cfg.q0_rad, 0, sizeof cfg.q0_rad);
    cfg.mount = CBSIM_MOUNT_HUNG;
    const double d[3] = {0.02, -0.015, 0.005};
    cfg.model_error.mass_scale = 1.05;
    cfg.model_error.inertia_scale = 1.2;
    memcpy(cfg.model_error.com_offset_m, d, sizeof d);
    cbsim_t sim;
    assert_int_equal(cbsim_init(&sim, &cfg), CB_OK);
    double m, c[3];
    ode_mass_com_b(&sim, &m, c);
    assert_near(m, 1.05 * CB_TOTAL_MASS_KG, 1e-9);
    /* ode_mass_com_b finds the pelvis frame from the pelvis body and the table's CoM, so it
     * sees the mass move with the bodies; the kinematic frame is where the joints are: the
     * pelvis origin = hinge anchor of joint 0 - R origin_m(joint 0) */
    dVector3 anchor;
    dJointGetHingeAnchor(cbsim_phys_joint(&sim, 0), anchor);
    const dReal *R = dBodyGetRotation(cbsim_phys_body(&sim, 0));
    const double *x0 = dBodyGetPosition(cbsim_phys_body(&sim, 0));
    double shift[3];
    for (int i = 0; i < 3; ++i) {
        const double *jo = cb_joints[0].origin_m;
        double origin =
            anchor[i] - (R[4 * i] * jo[0] + R[4 * i + 1] * jo[1] + R[4 * i + 2] * jo[2]);
        const double *cl = cb_links[0].com_m;
        /* where the helper put the origin minus where it is: R d */
        shift[i] =
            (x0[i] - (R[4 * i] * cl[0] + R[4 * i + 1] * cl[1] + R[4 * i + 2] * cl[2])) - origin;
    }
    for (int i = 0; i < 3; ++i) {
        c[i] += R[i] * shift[0] + R[4 + i] * shift[1] + R[8 + i] * shift[2];
    }
    assert_near(c[0], CB_ZERO_COM_X_M + d[0], 1e-9);
    assert_near(c[1], CB_ZERO_COM_Y_M + d[1], 1e-9);
    assert_near(c[2], CB_ZERO_COM_Z_M + d[2], 1e-9);
    for (int l = 0; l < CB_N_LINKS; ++l) {
        dMass dm;
        dBodyGetMass(cbsim_phys_body(&sim, l), &dm);
        assert_near(dm.mass, 1.05 * cb_links[l].mass_kg, 1e-12);
        assert_near(dm.I[0], 1.05 * 1.2 * cb_links[l].inertia_kgm2[0], 1e-12);
        assert_near(dm.I[6], 1.05 * 1.2 * cb_links[l].inertia_kgm2[5], 1e-12);
    }
    /* the truth the emulator reports is the perturbed robot's (same CoM as the ODE bodies) */
    cbsim_truth_t t;
    assert_int_equal(cbsim_observe(&sim, NULL, &t), CB_OK);
    double cw = 0.0, mw = 0.0;
    for (int l = 0; l < CB_N_LINKS; ++l) {
        dMass dm;
        dBodyGetMass(cbsim_phys_body(&sim, l), &dm);
        cw += dm.mass * dBodyGetPosition(cbsim_phys_body(&sim, l))[0];
        mw += dm.mass;
    }
    assert_near(t.com_w[0], cw / mw, 1e-12);
    cbsim_destroy(&sim);

    if (cbsim_has_hydraulics()) { /* supply pressure: at rest p_b = (p_s + p_t) / 2 */
        double pb[2];
        for (int k = 0; k < 2; ++k) {
            cbsim_config_default(&cfg);
            cfg.mount = CBSIM_MOUNT_HUNG;
            cfg.actuation = CBSIM_ACT_VALVE;
            cfg.model_error.supply_Pa = k ? 17e6 : 0.0;
            assert_int_equal(cbsim_init(&sim, &cfg), CB_OK);
            static cbsim_sensors_t sens;
            static const cbsim_actuation_t none; /* valves at null for one step */
            assert_int_equal(cbsim_step(&sim, &none, &sens, NULL), CB_OK);
            pb[k] = sens.p_b_Pa[3];
            cbsim_destroy(&sim);
        }
        assert_near(pb[0] - pb[1], 0.5 * (CB_SUPPLY_PA - 17e6), 2e4); /* one step of motion */
    }
    static const struct {
        int field;
        double v;
    } bad[] = {{0, 0.3}, {1, 0.0}, {2, 0.5}, {3, 0.0}, {4, 0.5e6}, {0, NAN}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        cbsim_config_default(&cfg);
        cbsim_model_error_t *e = &cfg.model_error;
        double *f[] = {&e->mass_scale, &e->inertia_scale, &e->com_offset_m[0],
                       &e->valve_bandwidth_scale, &e->supply_Pa};
        *f[bad[i].field] = bad[i].v;
        assert_int_equal(cbsim_init(&sim, &cfg), CB_ERR_RANGE);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mass_and_zero_com_match_tables),
        cmocka_unit_test(test_posture_com_and_angles),
        cmocka_unit_test(test_torque_sign),
        cmocka_unit_test(test_standing_placement),
        cmocka_unit_test(test_slope_placement),
        cmocka_unit_test(test_rejects_bad_config),
        cmocka_unit_test(test_model_error_changes_the_robot),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
