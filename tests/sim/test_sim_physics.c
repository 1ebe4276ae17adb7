/* Physics sanity of the emulator's ODE settings (the same stepper setup, step call and
 * contact generation as the CB world, hil/sim/cbsim_phys.h):
 *  - a passive single-hinge compound pendulum conserves energy within 1 % over 10 s, and its
 *    period matches the exact large-amplitude period 4 sqrt(Ip / (m g l)) K(sin(th0 / 2));
 *  - a box dropped on the ground rests at the penetration implied by the contact parameters,
 *    m g / (n k) for n corner contacts of stiffness k, and the contact force balances m g. */
#include <math.h>
#include <string.h>

#include "cb_test.h"

#include "cbsim.h"
#include "cbsim_phys.h"

#define H CB_JOINT_DT_S

/* complete elliptic integral of the first kind K(k) by the arithmetic-geometric mean */
static double ellip_k(double k)
{
    double a = 1.0, b = sqrt(1.0 - k * k);
    for (int i = 0; i < 40; ++i) {
        double an = 0.5 * (a + b);
        b = sqrt(a * b);
        a = an;
    }
    return M_PI / (2.0 * a);
}

static void test_pendulum_energy_and_period(void **state)
{
    (void)state;
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cbsim_phys_ode_acquire();
    dWorldID w = dWorldCreate();
    cbsim_phys_world_setup(w, &cfg.stepper);

    /* rod-like body: m = 2 kg, CoM l = 0.5 m below a hinge about world y */
    const double m = 2.0, l = 0.5, Ic = 0.02, th0 = 1.0;
    dBodyID b = dBodyCreate(w);
    dMass dm;
    dMassSetParameters(&dm, m, 0, 0, 0, Ic, Ic, Ic, 0, 0, 0);
    dBodySetMass(b, &dm);
    dBodySetGyroscopicMode(b, 1);
    dBodySetPosition(b, 0, 0, -l);
    dJointID j = dJointCreateHinge(w, 0);
    dJointAttach(j, b, 0);
    dJointSetHingeAnchor(j, 0, 0, 0);
    dJointSetHingeAxis(j, 0, 1, 0);
    /* release from th0 */
    dMatrix3 R;
    dRFromAxisAndAngle(R, 0, 1, 0, th0);
    dBodySetRotation(b, R);
    dBodySetPosition(b, -l * sin(th0), 0, -l * cos(th0));

    const double g = CB_GRAVITY_M_S2;
    double E0 = m * g * l * (1.0 - cos(th0)); /* zero at the bottom */
    double max_err = 0.0, prev_ang = dJointGetHingeAngle(j);
    double cross[8];
    int nc = 0;
    int n = (int)(10.0 / H + 0.5);
    for (int i = 1; i <= n; ++i) {
        assert_int_equal(cbsim_phys_step(w, &cfg.stepper, H), 0);
        const dReal *x = dBodyGetPosition(b), *v = dBodyGetLinearVel(b),
                    *om = dBodyGetAngularVel(b);
        double E = 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) +
                   0.5 * Ic * (om[0] * om[0] + om[1] * om[1] + om[2] * om[2]) + m * g * (x[2] + l);
        max_err = fmax(max_err, fabs(E - E0) / E0);
        double ang = dJointGetHingeAngle(j);
        if (prev_ang > 0.0 && ang <= 0.0 && nc < 8) { /* downward zero crossings, once a period */
            cross[nc++] = (i - 1 + prev_ang / (prev_ang - ang)) * H;
        }
        prev_ang = ang;
    }
    print_message("pendulum: max |E - E0| / E0 over 10 s = %.3g\n", max_err);
    assert_true(max_err < 0.01);
    double Ip = Ic + m * l * l;
    double T_exact = 4.0 * sqrt(Ip / (m * g * l)) * ellip_k(sin(0.5 * th0));
    assert_true(nc >= 4);
    double T = (cross[nc - 1] - cross[0]) / (nc - 1);
    assert_rel_near(T, T_exact, 1e-3, 0.0);
    dWorldDestroy(w);
    cbsim_phys_ode_release();
}

/* A box (10 kg, 0.2 x 0.3 x 0.1 m) dropped from 2 cm on the plane with the emulator's soft
 * contact comes to rest at depth m g / (4 k) (box-plane gives the 4 bottom corners). */
static void box_drop(double k, double c)
{
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    cfg.contact.stiffness_N_m = k;
    cfg.contact.damping_N_s_m = c;
    cbsim_phys_ode_acquire();
    dWorldID w = dWorldCreate();
    cbsim_phys_world_setup(w, &cfg.stepper);
    dJointGroupID grp = dJointGroupCreate(0);
    dGeomID plane = dCreatePlane(0, 0, 0, 1, 0);
    const double m = 10.0, sx = 0.2, sy = 0.3, sz = 0.1;
    dBodyID b = dBodyCreate(w);
    dMass dm;
    dMassSetBoxTotal(&dm, m, sx, sy, sz);
    dBodySetMass(b, &dm);
    dGeomID box = dCreateBox(0, sx, sy, sz);
    dGeomSetBody(box, b);
    dBodySetPosition(b, 0, 0, 0.5 * sz + 0.02);
    dSurfaceParameters surf;
    cbsim_phys_surface(&surf, &cfg.contact, H);
    dContact con[8];
    dJointFeedback fb[8];
    int n = 0;
    for (int i = 0; i < (int)(2.0 / H); ++i) {
        dJointGroupEmpty(grp);
        n = cbsim_phys_collide(w, grp, box, b, plane, &surf, 8, con, fb);
        assert_int_equal(cbsim_phys_step(w, &cfg.stepper, H), 0);
    }
    double depth = -(dBodyGetPosition(b)[2] - 0.5 * sz);
    double expect = m * CB_GRAVITY_M_S2 / (4.0 * k);
    print_message("box k = %.0f N/m: rest depth %.4g mm, m g / (4 k) = %.4g mm, %d contacts\n", k,
                  depth * 1e3, expect * 1e3, n);
    assert_int_equal(n, 4);
    assert_rel_near(depth, expect, 0.01, 0.0);
    double fz = 0.0;
    for (int i = 0; i < n; ++i) {
        fz += fb[i].f1[2];
        assert_near(con[i].geom.normal[2], 1.0, 1e-12); /* normal points into the box */
    }
    assert_rel_near(fz, m * CB_GRAVITY_M_S2, 1e-3, 0.0);
    assert_near(dBodyGetLinearVel(b)[2], 0.0, 1e-5);
    dGeomDestroy(box);
    dGeomDestroy(plane);
    dJointGroupDestroy(grp);
    dWorldDestroy(w);
    cbsim_phys_ode_release();
}

static void test_box_rests_at_contact_penetration(void **state)
{
    (void)state;
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    box_drop(cfg.contact.stiffness_N_m, cfg.contact.damping_N_s_m);
    box_drop(2.0e4, 500.0);
}

static void test_soft_erp_cfm_formula(void **state)
{
    (void)state;
    double erp, cfm;
    cbsim_soft_erp_cfm(1e5, 1e3, 2e-4, &erp, &cfm);
    /* h k = 20, h k + c = 1020 */
    assert_near(erp, 20.0 / 1020.0, 1e-15);
    assert_near(cfm, 1.0 / 1020.0, 1e-15);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pendulum_energy_and_period),
        cmocka_unit_test(test_box_rests_at_contact_penetration),
        cmocka_unit_test(test_soft_erp_cfm_formula),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
