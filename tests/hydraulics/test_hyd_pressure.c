/**
 * @file test_hyd_pressure.c
 * @brief Cylinder pressure dynamics of the actuator model:
 *   - blocked-piston pressure step response against the closed-form solution of
 *     dp/dt = (beta / V) kv x(t) sqrt(drop): sqrt(drop(t)) = sqrt(drop0) - beta kv X(t) / (2 V),
 *     X = integral of the spool opening (leakage off for the closed form);
 *   - hydraulic stiffness of the closed cylinder, beta (A_a^2 / V_a + A_b^2 / V_b), with areas
 *     and volumes computed here from bore, rod, stroke and hose volume;
 *   - the explicit rigid-body coupling the emulator uses is stable for every joint, with the
 *     link inertia divided by 4 (light configurations).
 */
#include "cb_test.h"
#include "hyd.h"
#include "jl_plant.h"

#define DT CB_JOINT_DT_S

static void test_blocked_piston_pressure_step(void **state)
{
    (void)state;
    const int joints[] = {CB_J_R_KNEE, CB_J_R_ELBOW, CB_J_NECK_ROT};
    for (size_t n = 0; n < sizeof joints / sizeof joints[0]; ++n) {
        int j = joints[n];
        hyd_params_t p;
        hyd_params_default(j, &p);
        p.leakage_m3_s_Pa = 0.0;
        hyd_actuator_t a;
        hyd_output_t o;
        assert_int_equal(hyd_init(&a, j, &p), CB_OK);
        const cb_actuator_desc_t *d = &cb_actuators[j];
        const cb_valve_desc_t *v = &cb_valves[d->valve];
        double Aa = M_PI / 4 * d->bore_m * d->bore_m;
        double Ab = Aa - M_PI / 4 * d->rod_m * d->rod_m;
        double kv = v->rated_flow_m3_s / sqrt(0.5 * v->rated_dp_Pa);
        double q = 0.5 * (cb_joints[j].lower_rad + cb_joints[j].upper_rad);
        double pa0 = 8e6, pb0 = 12e6, u = 0.3;
        hyd_set_pressures(&a, pa0, pb0);
        double X = 0, x_prev = 0, worst = 0;
        int checked = 0;
        for (int k = 0; k < 2000; ++k) {
            assert_int_equal(hyd_step(&a, DT, u * v->rated_current_A, q, 0.0, &o), CB_OK);
            X += 0.5 * (x_prev + o.spool) * DT;
            x_prev = o.spool;
            double Va = d->hose_volume_m3 + Aa * o.piston_pos_m;
            double Vb = d->hose_volume_m3 + Ab * (d->stroke_m - o.piston_pos_m);
            double sa = sqrt(CB_SUPPLY_PA - pa0) - CB_BULK_MODULUS_PA * kv * X / (2 * Va);
            double sb = sqrt(pb0 - CB_TANK_PA) - CB_BULK_MODULUS_PA * kv * X / (2 * Vb);
            if (sa * sa < 1e6 || sb * sb < 1e6) {
                break; /* closed form is for drops well above the laminar regularisation */
            }
            double ea = fabs(o.p_a_Pa - (CB_SUPPLY_PA - sa * sa)) / (CB_SUPPLY_PA - pa0);
            double eb = fabs(o.p_b_Pa - (CB_TANK_PA + sb * sb)) / (pb0 - CB_TANK_PA);
            worst = fmax(worst, fmax(ea, eb));
            ++checked;
        }
        print_message(
            "%s: blocked-piston step, %d samples, worst error %.3f %% of the initial drop\n",
            cb_joints[j].name, checked, 100 * worst);
        assert_true(checked > 10);
        assert_true(worst < 0.01);
    }
}

static void test_closed_cylinder_stiffness(void **state)
{
    (void)state;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        hyd_params_t p;
        hyd_params_default(j, &p);
        p.leakage_m3_s_Pa = 0.0;
        hyd_actuator_t a;
        hyd_output_t o0, o;
        assert_int_equal(hyd_init(&a, j, &p), CB_OK);
        const cb_actuator_desc_t *d = &cb_actuators[j];
        double Aa = M_PI / 4 * d->bore_m * d->bore_m;
        double Ab = Aa - M_PI / 4 * d->rod_m * d->rod_m;
        double q = cb_joints[j].lower_rad + 0.7 * (cb_joints[j].upper_rad - cb_joints[j].lower_rad);
        hyd_step(&a, DT, 0.0, q, 0.0, &o0);
        double dq = 1e-3;
        for (int k = 0; k < 10; ++k) {
            hyd_step(&a, DT, 0.0, q, dq, &o);
            q += dq * DT;
        }
        double dL = o.rod_length_m - o0.rod_length_m;
        double Va = d->hose_volume_m3 + Aa * o0.piston_pos_m;
        double Vb = d->hose_volume_m3 + Ab * (d->stroke_m - o0.piston_pos_m);
        double k_ref = CB_BULK_MODULUS_PA * (Aa * Aa / Va + Ab * Ab / Vb);
        assert_rel_near((o.hyd_force_N - o0.hyd_force_N) / dL, -k_ref, 0.01, 0);
        assert_rel_near(hyd_stiffness_N_m(&p, o0.rod_length_m), k_ref, 1e-9, 0);
    }
}

static void test_explicit_coupling_is_stable_for_light_links(void **state)
{
    (void)state;
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        hyd_actuator_t a;
        hyd_output_t o;
        assert_int_equal(hyd_init(&a, j, NULL), CB_OK);
        double I = 0.25 * jl_subtree_inertia(j);
        double q = 0.5 * (cb_joints[j].lower_rad + cb_joints[j].upper_rad), dq = 0.2;
        double first = 0, last = 0;
        const int n = 1000, win = 100;
        for (int k = 0; k < n; ++k) {
            assert_int_equal(hyd_step(&a, DT, 0.0, q, dq, &o), CB_OK);
            dq += DT * o.tau_Nm / I; /* as ODE: velocity first, then position */
            q += DT * dq;
            assert_true(isfinite(dq));
            if (k < win) {
                first = fmax(first, fabs(dq));
            }
            if (k >= n - win) {
                last = fmax(last, fabs(dq));
            }
        }
        if (!(last < 0.5 * first)) {
            fail_msg("%s: oscillation does not decay (first %.3g, last %.3g rad/s)",
                     cb_joints[j].name, first, last);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_blocked_piston_pressure_step),
        cmocka_unit_test(test_closed_cylinder_stiffness),
        cmocka_unit_test(test_explicit_coupling_is_stable_for_light_links),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
