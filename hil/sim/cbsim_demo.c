/* cbsim_demo: run the emulator alone with an in-process stand-in controller (a per-joint PD
 * holding the initial posture: NOT the paper's balance controller) and print / write ground
 * truth. Usage: cbsim_demo [options]; see usage() or docs/emulator.md. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cbsim.h"
#include "cbsim_standin.h"

static void usage(void)
{
    fprintf(stderr,
            "usage: cbsim_demo [-s stand|hung|push|side|shake|escort|slope|block] [-t seconds]\n"
            "                  [-o truth.csv] [-d decimate] [-c box|spheres] [-i iterations]\n"
            "                  [-a torque|valve] [-e ode|mujoco] [--seed N] [--noise]\n"
            "Runs the CB emulator with a stand-in per-joint PD on ideal torques, or (-a valve)\n"
            "a proportional valve-current position servo through cbhyd; neither is the\n"
            "paper's controller. Prints a summary every 0.5 s;\n"
            "and prints a summary every 0.5 s; -o writes ground truth (every d-th tick).\n");
}

static int scenario(cbsim_config_t *cfg, const char *name)
{
    if (strcmp(name, "stand") == 0) {
        return 0;
    }
    if (strcmp(name, "hung") == 0) {
        cfg->mount = CBSIM_MOUNT_HUNG;
        return 0;
    }
    if (strcmp(name, "push") == 0 || strcmp(name, "side") == 0) {
        /* a backward (or sideways) half-sine push on the chest, as in the paper's Fig. 10/12 */
        cfg->n_pushes = 1;
        cbsim_push_t *p = &cfg->pushes[0];
        p->link = CB_L_CHEST;
        p->point_l[2] = 0.2;
        if (name[0] == 'p') {
            p->force_w[0] = -80.0;
        } else {
            p->force_w[1] = 80.0;
        }
        p->t_start_s = 0.5;
        p->duration_s = 0.3;
        p->profile = CBSIM_PROFILE_HALF_SINE;
        return 0;
    }
    if (strcmp(name, "shake") == 0 || strcmp(name, "escort") == 0) {
        /* a person holding the right hand: shaking it at 1 Hz, or walking it forward */
        cfg->n_hands = 1;
        cbsim_hand_t *h = &cfg->hands[0];
        h->link = CB_L_R_HAND;
        h->point_l[2] = -0.08;
        h->center_is_relative = 1;
        h->stiffness_N_m = 400.0;
        h->damping_N_s_m = 40.0;
        h->max_force_N = 60.0;
        h->t_start_s = 0.3;
        h->t_stop_s = 1e9;
        if (name[1] == 'h') {
            h->amplitude_w[2] = 0.08;
            h->freq_hz = 1.0;
        } else {
            h->velocity_w[0] = 0.05;
        }
        return 0;
    }
    if (strcmp(name, "slope") == 0) {
        cfg->ground.slope_rad = 0.05;
        return 0;
    }
    if (strcmp(name, "block") == 0) {
        /* a 3 cm block under the left foot; its knee is bent more to reach it */
        cfg->ground.block_enabled = 1;
        cfg->ground.block_center_w[0] = 0.0;
        cfg->ground.block_center_w[1] = 0.09;
        cfg->ground.block_center_w[2] = 0.015;
        cfg->ground.block_size_m[0] = 0.4;
        cfg->ground.block_size_m[1] = 0.2;
        cfg->ground.block_size_m[2] = 0.03;
        /* shorten the left leg by 3 cm with the foot kept flat: thigh and shank (0.38, 0.37 m)
         * both tilt by 0.25 + d with 0.75 (cos 0.25 - cos(0.25 + d)) = 0.03, d = 0.129 rad */
        cfg->q0_rad[CB_J_L_HIP_FLEX] -= 0.129;
        cfg->q0_rad[CB_J_L_KNEE] += 0.258;
        cfg->q0_rad[CB_J_L_ANKLE_FLEX] -= 0.129;
        return 0;
    }
    return -1;
}

int main(int argc, char **argv)
{
    cbsim_config_t cfg;
    cbsim_config_default(&cfg);
    const char *name = "stand", *out = NULL;
    double T = 3.0;
    int dec = 25, noise = 0;
    for (int i = 1; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage();
            return 0;
        } else if (strcmp(a, "--noise") == 0) {
            noise = 1;
        } else if (v == NULL) {
            usage();
            return 2;
        } else if (strcmp(a, "-s") == 0) {
            name = v, ++i;
        } else if (strcmp(a, "-t") == 0) {
            T = atof(v), ++i;
        } else if (strcmp(a, "-o") == 0) {
            out = v, ++i;
        } else if (strcmp(a, "-d") == 0) {
            dec = atoi(v) > 0 ? atoi(v) : 1, ++i;
        } else if (strcmp(a, "-c") == 0) {
            cfg.contact.sole_geom = strcmp(v, "spheres") == 0 ? CBSIM_SOLE_SPHERES : CBSIM_SOLE_BOX;
            ++i;
        } else if (strcmp(a, "-a") == 0) {
            cfg.actuation = strcmp(v, "valve") == 0 ? CBSIM_ACT_VALVE : CBSIM_ACT_TORQUE;
            ++i;
        } else if (strcmp(a, "-e") == 0 && v != NULL) {
            cfg.engine = strcmp(v, "mujoco") == 0 ? CBSIM_ENGINE_MUJOCO : CBSIM_ENGINE_ODE;
            ++i;
        } else if (strcmp(a, "-i") == 0) {
            cfg.stepper.iterations = atoi(v), ++i;
        } else if (strcmp(a, "--seed") == 0) {
            cfg.seed = strtoull(v, NULL, 10), ++i;
        } else {
            usage();
            return 2;
        }
    }
    if (scenario(&cfg, name) != 0) {
        usage();
        return 2;
    }
    if (noise) {
        for (int k = 0; k < 3; ++k) {
            cfg.sensors.gyro_noise_rad_s = 0.002;
            cfg.sensors.acc_noise_m_s2 = 0.02;
            cfg.sensors.gyro_bias_rad_s[k] = 0.001;
        }
        cfg.sensors.load_cell_noise_N = 5.0;
    }
    /* hold the posture the emulator was started in (with the slope-adapted ankles) */
    double qref[CB_N_JOINTS];
    memcpy(qref, cfg.q0_rad, sizeof qref);
    if (cfg.adapt_ankles_to_slope) {
        qref[CB_J_R_ANKLE_FLEX] -= cfg.ground.slope_rad;
        qref[CB_J_L_ANKLE_FLEX] -= cfg.ground.slope_rad;
    }
    cbsim_t sim;
    cb_status_t st = cbsim_init(&sim, &cfg);
    if (st != CB_OK) {
        fprintf(stderr, "cbsim_init: %s\n", cb_status_str(st));
        return 1;
    }
    cbsim_pd_t pd;
    cbsim_pd_init(&pd, qref);
    cbsim_valve_servo_t vs;
    cbsim_valve_servo_init(&vs, qref);
    FILE *f = NULL;
    if (out != NULL) {
        f = fopen(out, "w");
        if (f == NULL) {
            perror(out);
            return 1;
        }
        fprintf(f, "t_s,base_x,base_y,base_z,com_x,com_y,com_z,cop_x,cop_y,"
                   "fR_x,fR_y,fR_z,fL_x,fL_y,fL_z,copR_x,copR_y,copL_x,copL_y,"
                   "ext_x,ext_y,ext_z,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,fallen,"
                   "rknee_rod_N,rknee_pa_Pa,rknee_pb_Pa,rknee_tau_Nm");
        for (int k = 0; k < CB_N_JOINTS; ++k) {
            fprintf(f, ",q_%s", cb_joints[k].name);
        }
        fprintf(f, "\n");
    }
    printf("cbsim_demo: scenario %s, %.2f s, %s soles, QuickStep %d it, stand-in %s "
           "(not the paper's controller)\n",
           name, T, cfg.contact.sole_geom == CBSIM_SOLE_BOX ? "box" : "sphere",
           cfg.stepper.iterations,
           cfg.actuation == CBSIM_ACT_VALVE ? "valve P-servo through cbhyd"
                                            : "per-joint PD on ideal torques");
    cbsim_sensors_t s;
    cbsim_truth_t t;
    cbsim_observe(&sim, &s, &t);
    cbsim_actuation_t in;
    memset(&in, 0, sizeof in);
    long n = (long)(T / CB_JOINT_DT_S + 0.5);
    for (long i = 0; i < n; ++i) {
        if (cfg.actuation == CBSIM_ACT_VALVE) {
            cbsim_valve_servo_current(&vs, s.q_rad, in.valve_current_A);
        } else {
            cbsim_pd_torque(&pd, s.q_rad, t.dq_rad_s, in.tau_Nm);
        }
        st = cbsim_step(&sim, &in, &s, &t);
        if (st != CB_OK) {
            fprintf(stderr, "cbsim_step: %s at t = %.4f s\n", cb_status_str(st), t.t_s);
            break;
        }
        if (f != NULL && (i + 1) % dec == 0) {
            fprintf(f, "%.4f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f", t.t_s, t.base_pos_w[0],
                    t.base_pos_w[1], t.base_pos_w[2], t.com_w[0], t.com_w[1], t.com_w[2],
                    t.cop_w[0], t.cop_w[1]);
            for (int k = 0; k < CB_N_SOLES; ++k) {
                fprintf(f, ",%.3f,%.3f,%.3f", t.sole_force_w[k][0], t.sole_force_w[k][1],
                        t.sole_force_w[k][2]);
            }
            for (int k = 0; k < CB_N_SOLES; ++k) {
                fprintf(f, ",%.6f,%.6f", t.sole_cop_w[k][0], t.sole_cop_w[k][1]);
            }
            fprintf(f, ",%.3f,%.3f,%.3f,%.5f,%.5f,%.5f,%.4f,%.4f,%.4f,%d", t.ext_force_w[0],
                    t.ext_force_w[1], t.ext_force_w[2], s.gyro_b[0], s.gyro_b[1], s.gyro_b[2],
                    s.acc_b[0], s.acc_b[1], s.acc_b[2], t.fallen);
            fprintf(f, ",%.2f,%.0f,%.0f,%.3f", s.rod_force_N[CB_J_R_KNEE], s.p_a_Pa[CB_J_R_KNEE],
                    s.p_b_Pa[CB_J_R_KNEE], t.tau_Nm[CB_J_R_KNEE]);
            for (int k = 0; k < CB_N_JOINTS; ++k) {
                fprintf(f, ",%.6f", s.q_rad[k]);
            }
            fprintf(f, "\n");
        }
        if ((i + 1) % 2500 == 0 || i + 1 == n) {
            printf("t=%5.2f base z=%.4f com=(%+.4f %+.4f %.4f) cop=(%+.4f %+.4f) "
                   "fz R/L=%6.1f/%6.1f N ext=(%+.1f %+.1f %+.1f) N drift=%.1e m%s\n",
                   t.t_s, t.base_pos_w[2], t.com_w[0], t.com_w[1], t.com_w[2], t.cop_w[0],
                   t.cop_w[1], t.sole_force_w[0][2], t.sole_force_w[1][2], t.ext_force_w[0],
                   t.ext_force_w[1], t.ext_force_w[2], t.max_joint_error_m,
                   t.fallen ? " FALLEN" : "");
        }
    }
    if (t.fallen) {
        printf("fell at t = %.3f s (reason %d, link %d)\n", t.fall_t_s, t.fall_reason, t.fall_link);
    }
    if (f != NULL) {
        fclose(f);
        printf("ground truth written to %s\n", out);
    }
    cbsim_destroy(&sim);
    return t.fallen ? 3 : 0;
}
