/**
 * @file fuzz_operator_script.c
 * @brief libFuzzer: the WBC's scripted operator (hil/operator/operator_script.c): a scenario
 *        file's command timeline loaded, then played through op_script_due at the times it
 *        names, every command it emits going through cmd_sm_handle (properties of
 *        fuzz_cmd_check.h), and the joint trajectories through op_script_joint_targets.
 * Properties: a failed load leaves the script untouched and says why; a loaded timeline is
 * ordered, its indices are valid; op_script_due ends (returns 0) at every time; its commands
 * are stamped now with increasing seq; joint targets are finite and inside the joint limits.
 */
#include "operator/operator_script.h"
#include "fuzz_cmd_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define MAX_TIMES 96

static int cmp_i64(const void *a, const void *b)
{
    const int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

/* a time the firmware calls the script at: v + dt, if inside a run (< 4 months) */
static void add_time(int64_t *t, int *n, int64_t v, int64_t dt)
{
    if (*n < MAX_TIMES && v >= 0 && v <= (int64_t)1e13) {
        t[(*n)++] = v + dt;
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static op_script_t s, ref, empty;
    static cmd_sm_t sm;
    static wbc_output_t wout;
    char err[256];
    memset(&s, 0x3C, sizeof s);
    memcpy(&ref, &s, sizeof ref);
    memset(err, 'x', sizeof err);
    const cb_status_t st = op_script_load(&s, fz_as_file(data, size), err, (int)sizeof err);
    if (st != CB_OK) {
        FUZZ_CHECK(st == CB_ERR_ARG || st == CB_ERR_RANGE || st == CB_ERR_IO, "status %d", st);
        FUZZ_CHECK(memchr(err, '\0', sizeof err) != NULL && err[0] != '\0', "error message");
        /* the script is untouched or the empty one (op_script_load(NULL)), never half-loaded */
        FUZZ_CHECK(op_script_load(&empty, NULL, err, (int)sizeof err) == CB_OK, "empty");
        FUZZ_CHECK(memcmp(&s, &ref, sizeof s) == 0 || memcmp(&s, &empty, sizeof s) == 0,
                   "failed load left a partial script");
        return 0;
    }
    FUZZ_CHECK(s.n_cmds >= 0 && s.n_cmds <= OP_MAX_CMDS && s.n_traj >= 0 && s.n_traj <= OP_MAX_TRAJ,
               "counts");
    int64_t times[MAX_TIMES];
    int nt = 0;
    for (int i = 0; i < s.n_cmds; ++i) {
        const op_cmd_t *c = &s.cmd[i];
        FUZZ_CHECK(c->t_us >= 0 && (i == 0 || c->t_us >= s.cmd[i - 1].t_us), "command %d time", i);
        FUZZ_CHECK(c->mode >= CMD_MODE_KEEP && c->mode < CMD_MODE_FAULT, "command %d mode", i);
        FUZZ_CHECK(c->task >= -1 && c->task < CB_MAX_TASKS, "command %d task", i);
        add_time(times, &nt, c->t_us, 0);
        add_time(times, &nt, c->t_us, 10000);
    }
    for (int i = 0; i < s.n_traj; ++i) {
        const op_traj_t *tr = &s.traj[i];
        FUZZ_CHECK(tr->joint >= -1 && tr->joint < CB_N_JOINTS && tr->task >= -1 &&
                       tr->task < CB_MAX_TASKS,
                   "trajectory %d target", i);
        add_time(times, &nt, tr->t0_us, 0);
        add_time(times, &nt, tr->t0_us, 20000);
        add_time(times, &nt, tr->t1_us, 0);
    }
    qsort(times, (size_t)nt, sizeof times[0], cmp_i64);

    /* a standing robot: CoM over the feet, hands and soles where the model has them */
    memset(&wout, 0, sizeof wout);
    wout.com_w_m[2] = 0.87;
    const cmd_support_t *feet = fz_support(1);
    for (int i = 0; i < CB_MAX_CONTACTS; ++i) {
        wout.contact_w_m[i][0] = feet->xy_m[i % feet->n][0];
        wout.contact_w_m[i][1] = feet->xy_m[i % feet->n][1];
    }
    const double task_w[CB_MAX_TASKS][3] = {
        {0.3, -0.3, 1.0}, {0.3, 0.3, 1.0}, {0.03, -0.11, 0.0}, {0.03, 0.11, 0.0}};
    memcpy(wout.task_w_m, task_w, sizeof task_w);
    FUZZ_CHECK(cmd_sm_init(&sm, NULL, 0) == CB_OK, "init");

    double q_now[CB_N_JOINTS], q_des[CB_N_JOINTS], dq_des[CB_N_JOINTS];
    uint8_t active[CB_N_JOINTS];
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        q_now[j] = 0.5 * (cb_joints[j].lower_rad + cb_joints[j].upper_rad);
    }
    int32_t last_seq = 0;
    for (int i = 0; i < nt; ++i) {
        const int64_t now = times[i];
        cb_command_t c;
        int k = 0;
        while (op_script_due(&s, now, &wout, &c)) {
            FUZZ_CHECK(++k <= OP_MAX_CMDS + 1, "op_script_due does not end at t = %lld us",
                       (long long)now);
            FUZZ_CHECK(c.t_us == now && c.seq > last_seq && c.arm_key == CMD_ARM_KEY,
                       "command stamp");
            last_seq = c.seq;
            cmd_result_t r;
            fz_cmd_apply(&sm, &c, feet, now, &r);
        }
        const int n = op_script_joint_targets(&s, now, q_now, active, q_des, dq_des);
        int m = 0;
        for (int j = 0; j < CB_N_JOINTS; ++j) {
            if (!active[j]) {
                continue;
            }
            ++m;
            FUZZ_CHECK(isfinite(q_des[j]) && q_des[j] >= cb_joints[j].lower_rad &&
                           q_des[j] <= cb_joints[j].upper_rad && isfinite(dq_des[j]),
                       "joint %s target q %g dq %g", cb_joints[j].name, q_des[j], dq_des[j]);
        }
        FUZZ_CHECK(n >= m, "joint target count %d < %d", n, m);
    }
    return 0;
}
