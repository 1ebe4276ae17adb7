/* cbsim: the emulator process of a HIL run and the time master of the lockstep.
 *
 *   cbsim --scenario FILE --shm /NAME --run-dir DIR [--short] [--realtime]
 *
 * Each 0.2 ms tick: sample sensors -> wiring (shared memory) -> joint boards answer with valve
 * currents -> every 5th tick the WBC runs (in parallel with the physics step) -> step ODE.
 * Writes DIR/truth.bin (float64 records, columns in DIR/truth.json) for the metrics, and
 * prints progress lines "progress t_s=... rtf=..." on stdout. Exit codes: 0 finished,
 * 2 bad arguments or scenario, 3 a firmware peer failed (message on stderr), 4 emulator error.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cbsim.h"
#include "port/hil/cb_lockstep.h"
#include "scenario_cfg.h"

static volatile sig_atomic_t s_stop;
static void on_signal(int sig)
{
    (void)sig;
    s_stop = 1;
}

static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* ---- truth record: one row of float64 per record_divisor ticks --------------------------- */
typedef struct {
    const char *name;
    int n;
} col_t;
static const col_t s_cols[] = {
    {"t_s", 1},
    {"com_w", 3},
    {"com_vel_w", 3},
    {"cop_w", 3},
    {"sole_force_r_w", 3},
    {"sole_force_l_w", 3},
    {"sole_contact", 2},
    {"base_pos_w", 3},
    {"base_quat_w", 4},
    {"ext_force_w", 3},
    {"fallen", 1},
    {"q_rad", CB_N_JOINTS},
    {"dq_rad_s", CB_N_JOINTS},
    {"tau_Nm", CB_N_JOINTS},
    {"corner_fz_N", CB_N_CONTACTS},
    {"hand_target_w", 3},
    {"hand_point_w", 3},
    {"push_point_w", 3},
    {"valve_current_A", CB_N_JOINTS},
    {"max_joint_error_m", 1},
    {"corner_pos_w", 3 * CB_N_CONTACTS},
    {"sole_center_w", 3 * CB_N_SOLES},
    {"sole_x_w", 3 * CB_N_SOLES},
    {"push_force_w", 3},
    {"hand_force_w", 3},
};
#define N_COLS_MAX 256

static int record_row(const cbsim_truth_t *t, const double *valve, double *row)
{
    int k = 0;
#define PUT(ptr, n)                                                                                \
    do {                                                                                           \
        for (int i_ = 0; i_ < (n); ++i_) {                                                         \
            row[k++] = (double)(ptr)[i_];                                                          \
        }                                                                                          \
    } while (0)
    row[k++] = t->t_s;
    PUT(t->com_w, 3);
    PUT(t->com_vel_w, 3);
    PUT(t->cop_w, 3);
    PUT(t->sole_force_w[0], 3);
    PUT(t->sole_force_w[1], 3);
    PUT(t->sole_in_contact, 2);
    PUT(t->base_pos_w, 3);
    PUT(t->base_quat_w, 4);
    PUT(t->ext_force_w, 3);
    row[k++] = t->fallen;
    PUT(t->q_rad, CB_N_JOINTS);
    PUT(t->dq_rad_s, CB_N_JOINTS);
    PUT(t->tau_Nm, CB_N_JOINTS);
    PUT(t->corner_normal_force_N, CB_N_CONTACTS);
    PUT(t->hand_target_w[0], 3);
    PUT(t->hand_point_w[0], 3);
    PUT(t->push_point_w[0], 3);
    PUT(valve, CB_N_JOINTS);
    row[k++] = t->max_joint_error_m;
    PUT((const double *)t->corner_pos_w, 3 * CB_N_CONTACTS);
    PUT((const double *)t->sole_center_w, 3 * CB_N_SOLES);
    PUT((const double *)t->sole_x_w, 3 * CB_N_SOLES);
    PUT(t->push_force_w[0], 3);
    PUT(t->hand_force_w[0], 3);
#undef PUT
    return k;
}

static void write_columns(const char *dir, int n_cols)
{
    char path[512];
    snprintf(path, sizeof path, "%s/truth.json", dir);
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        return;
    }
    /* the emulated robot's mass (Σ f_z = m g checks use the truth's mass, not the model's) */
    double mass = 0.0;
    for (int l = 0; l < CB_N_LINKS; ++l) {
        mass += cb_links[l].mass_kg;
    }
    fprintf(f, "{\"dtype\": \"float64\", \"n_cols\": %d, \"mass_kg\": %.17g, \"columns\": [",
            n_cols, mass);
    for (size_t i = 0; i < sizeof s_cols / sizeof s_cols[0]; ++i) {
        fprintf(f, "%s[\"%s\", %d]", i ? ", " : "", s_cols[i].name, s_cols[i].n);
    }
    fprintf(f, "]}\n");
    fclose(f);
}

static void usage(void)
{
    fprintf(stderr, "usage: cbsim --scenario FILE --shm /NAME --run-dir DIR [--short] "
                    "[--realtime] [--peer-timeout-ms N]\n");
}

int main(int argc, char **argv)
{
    const char *scen_path = NULL, *shm_name = NULL, *run_dir = NULL;
    int short_run = 0, realtime = 0, peer_timeout_ms = 5000;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--scenario") && i + 1 < argc) {
            scen_path = argv[++i];
        } else if (!strcmp(argv[i], "--shm") && i + 1 < argc) {
            shm_name = argv[++i];
        } else if (!strcmp(argv[i], "--run-dir") && i + 1 < argc) {
            run_dir = argv[++i];
        } else if (!strcmp(argv[i], "--short")) {
            short_run = 1;
        } else if (!strcmp(argv[i], "--realtime")) {
            realtime = 1;
        } else if (!strcmp(argv[i], "--peer-timeout-ms") && i + 1 < argc) {
            peer_timeout_ms = atoi(argv[++i]);
        } else {
            usage();
            return 2;
        }
    }
    if (scen_path == NULL || shm_name == NULL || run_dir == NULL) {
        usage();
        return 2;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);

    static scenario_cfg_t sc;
    char err[256];
    if (scenario_cfg_load(scen_path, short_run, &sc, err, sizeof err) != CB_OK) {
        fprintf(stderr, "cbsim: scenario error: %s\n", err);
        return 2;
    }
    static cbsim_t sim;
    cb_status_t st = cbsim_init(&sim, &sc.sim);
    if (st != CB_OK) {
        fprintf(stderr, "cbsim: cbsim_init failed: %s\n", cb_status_str(st));
        return 4;
    }
    cb_ls_t ls;
    if (cb_ls_create(&ls, shm_name) != CB_OK) {
        fprintf(stderr, "cbsim: cannot create shared memory %s: %s\n", shm_name, strerror(errno));
        cbsim_destroy(&sim);
        return 4;
    }
    char path[512];
    snprintf(path, sizeof path, "%s/truth.bin", run_dir);
    FILE *rec = fopen(path, "wb");
    if (rec == NULL) {
        fprintf(stderr, "cbsim: cannot write %s\n", path);
        cb_ls_close(&ls);
        cbsim_destroy(&sim);
        return 2;
    }
    printf("cbsim: scenario %s, %.2f s%s, mount %s, actuation %s, lockstep shm %s\n", sc.name,
           sc.duration_s, short_run ? " (short)" : "",
           sc.sim.mount == CBSIM_MOUNT_HUNG ? "hung" : "ground",
           sc.sim.actuation == CBSIM_ACT_VALVE ? "hydraulic valves" : "ideal torque", shm_name);
    fflush(stdout);

    int rc = 0;
    if (cb_ls_wait_attached(&ls, (1 << CB_LS_ROLE_JOINT) | (1 << CB_LS_ROLE_WBC), 15000) != CB_OK) {
        fprintf(stderr, "cbsim: %s\n", ls.shm->fault);
        rc = 3;
    }

    static cbsim_sensors_t sens;
    static cbsim_truth_t truth;
    static cbsim_actuation_t act;
    static double row[N_COLS_MAX];
    cbsim_observe(&sim, &sens, &truth);
    const uint64_t n_ticks = (uint64_t)llround(sc.duration_s * 1e6 / CB_JOINT_PERIOD_US);
    const double t_wall0 = wall_s();
    double next_progress = 0.0;
    int n_cols = 0;
    for (uint64_t k = 0; rc == 0 && k < n_ticks && !s_stop; ++k) {
        /* 1. the wiring: sensors of tick k to the boards and the IMU to the WBC */
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            ls.shm->joint[j].encoder_counts =
                (int32_t)lround(sens.q_rad[j] * CB_LS_ENCODER_COUNTS_PER_REV / (2.0 * M_PI));
            ls.shm->joint[j].rod_force_N = sens.rod_force_N[j];
            ls.shm->joint[j].p_a_Pa = sens.p_a_Pa[j];
            ls.shm->joint[j].p_b_Pa = sens.p_b_Pa[j];
        }
        memcpy(ls.shm->gyro_rad_s, sens.gyro_b, sizeof sens.gyro_b);
        memcpy(ls.shm->accel_m_s2, sens.acc_b, sizeof sens.acc_b);
        /* 2. joint boards */
        if (cb_ls_go(&ls, CB_LS_ROLE_JOINT, k) != CB_OK ||
            cb_ls_wait_done(&ls, CB_LS_ROLE_JOINT, k, peer_timeout_ms) != CB_OK) {
            rc = 3;
            break;
        }
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            act.valve_current_A[j] = ls.shm->valve_current_A[j];
            act.tau_Nm[j] = ls.shm->tau_ideal_Nm[j];
        }
        /* 3. WBC every CB_WBC_DIVISOR ticks, overlapped with the physics step */
        const int wbc_tick = (k % CB_WBC_DIVISOR) == 0;
        if (wbc_tick && cb_ls_go(&ls, CB_LS_ROLE_WBC, k) != CB_OK) {
            rc = 3;
            break;
        }
        st = cbsim_step(&sim, &act, &sens, &truth);
        if (st != CB_OK) {
            fprintf(stderr, "cbsim: physics step failed at t=%.4f s: %s\n", truth.t_s,
                    cb_status_str(st));
            cb_ls_stop(&ls, "emulator physics failure");
            rc = 4;
            break;
        }
        if (wbc_tick && cb_ls_wait_done(&ls, CB_LS_ROLE_WBC, k, peer_timeout_ms) != CB_OK) {
            rc = 3;
            break;
        }
        if (k % (uint64_t)sc.record_divisor == 0) {
            n_cols = record_row(&truth, act.valve_current_A, row);
            fwrite(row, sizeof row[0], (size_t)n_cols, rec);
        }
        /* progress + optional real-time pacing */
        double el = wall_s() - t_wall0;
        if (truth.t_s >= next_progress) {
            printf("progress t_s=%.3f rtf=%.2f fallen=%d com_z=%.3f mode=%d com_err_xy=%.4f "
                   "com_err_z=%.4f z_ctrl=%d\n",
                   truth.t_s, el > 0 ? truth.t_s / el : 0.0, truth.fallen, truth.com_w[2],
                   (int)ls.shm->wbc_mode, ls.shm->wbc_com_err_xy_m, ls.shm->wbc_com_err_z_m,
                   (int)ls.shm->wbc_height_ctrl);
            fflush(stdout);
            next_progress += 0.25;
        }
        if (realtime && truth.t_s > el) {
            usleep((useconds_t)((truth.t_s - el) * 1e6));
        }
    }
    double el = wall_s() - t_wall0;
    if (rc == 3) {
        fprintf(stderr, "cbsim: lockstep fault: %s\n", ls.shm->fault);
    }
    printf("done t_s=%.3f wall_s=%.3f rtf=%.3f fallen=%d rc=%d\n", truth.t_s, el,
           el > 0 ? truth.t_s / el : 0.0, truth.fallen, rc);
    fflush(stdout);
    fclose(rec);
    write_columns(run_dir, n_cols);
    cb_ls_stop(&ls, rc == 0 ? (s_stop ? "emulator interrupted" : "run complete") : NULL);
    cb_ls_close(&ls);
    cbsim_destroy(&sim);
    return rc ? rc : (s_stop ? 130 : 0);
}
