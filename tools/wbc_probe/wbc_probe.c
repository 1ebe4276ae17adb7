/* wbc_probe: JSON lines on stdin -> one JSON line per input on stdout, running the firmware
 * whole-body controller (firmware/wbc) on each line. Host tool; format in docs/wbc_probe.md. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "jsonl.h"
#include "wbc/wbc.h"

static js_doc_t g_doc;
static wbc_t g_wbc;
static wbc_config_t g_cfg;
static wbc_input_t g_in;

/* reads up to n numbers of array node `a` into v; returns count read (-1 if not array) */
static int read_vec(int a, double *v, int n)
{
    if (a < 0 || g_doc.nodes[a].type != JS_ARR) {
        return -1;
    }
    int i = 0;
    for (int c = g_doc.nodes[a].first_child; c >= 0 && i < n; c = g_doc.nodes[c].next) {
        v[i++] = g_doc.nodes[c].type == JS_NULL ? NAN : g_doc.nodes[c].num;
    }
    return i;
}

static int get_num(int obj, const char *key, double *v)
{
    int c = js_get(&g_doc, obj, key);
    if (c < 0 || (g_doc.nodes[c].type != JS_NUM && g_doc.nodes[c].type != JS_BOOL &&
                  g_doc.nodes[c].type != JS_NULL)) {
        return 0;
    }
    *v = g_doc.nodes[c].type == JS_NULL ? NAN : g_doc.nodes[c].num;
    return 1;
}

/* "kp": 100 or [100, 100, 200] */
static void get_vec_or_scalar(int obj, const char *key, double v[3])
{
    double s;
    if (get_num(obj, key, &s)) {
        v[0] = v[1] = v[2] = s;
    } else {
        read_vec(js_get(&g_doc, obj, key), v, 3);
    }
}

static void read_mask(int a, uint8_t *m, int n)
{
    double v[64];
    int k = read_vec(a, v, n < 64 ? n : 64);
    for (int i = 0; i < k; ++i) {
        m[i] = v[i] != 0.0;
    }
}

static const struct {
    const char *name;
    uint32_t bit;
} k_flags[] = {
    {"inertia", WBC_CMD_INERTIA_CORRECTION},
    {"ff", WBC_CMD_COM_FEEDFORWARD},
    {"task_comp", WBC_CMD_TASK_GAF_COMP},
    {"task_no_balance", WBC_CMD_TASK_NO_BALANCE},
    {"yaw", WBC_CMD_YAW_CONTROL},
    {"yaw_swing", WBC_CMD_YAW_SWING_COMP},
    {"orient", WBC_CMD_ORIENT_CONTROL},
    {"weight_normal", WBC_CMD_HORIZ_WEIGHT_NORMAL},
    {"posture", WBC_CMD_POSTURE},
};

static const char *k_modes[] = {"idle", "hung", "gcomp", "balance"};

static int apply_line(int root, char *err, size_t errn)
{
    wbc_input_t *in = &g_in;
    wbc_command_t *c = &in->cmd;
    double v;
    if (get_num(root, "t_us", &v)) {
        in->t_us = (int64_t)v;
    } else {
        in->t_us += CB_WBC_PERIOD_US;
    }
    read_vec(js_get(&g_doc, root, "q"), in->q_rad, CB_N_JOINTS);
    read_vec(js_get(&g_doc, root, "dq"), in->dq_rad_s, CB_N_JOINTS);
    read_vec(js_get(&g_doc, root, "gyro"), in->gyro_rad_s, 3);
    read_vec(js_get(&g_doc, root, "accel"), in->accel_m_s2, 3);
    if (read_vec(js_get(&g_doc, root, "quat"), in->att_quat_wb, 4) == 4) {
        in->att_override = 1;
        memset(in->att_w_b_rad_s, 0, sizeof in->att_w_b_rad_s);
    }
    read_vec(js_get(&g_doc, root, "omega"), in->att_w_b_rad_s, 3);
    if (get_num(root, "imu", &v) && v != 0.0) {
        in->att_override = 0;
    }
    int m = js_get(&g_doc, root, "mode");
    if (m >= 0) {
        if (g_doc.nodes[m].type != JS_STR) {
            snprintf(err, errn, "mode must be a string");
            return -1;
        }
        int found = 0;
        for (int i = 0; i < 4; ++i) {
            if (!strcmp(g_doc.nodes[m].str, k_modes[i])) {
                c->mode = (wbc_mode_t)i;
                found = 1;
            }
        }
        if (!found) {
            snprintf(err, errn, "unknown mode '%s'", g_doc.nodes[m].str);
            return -1;
        }
    }
    read_vec(js_get(&g_doc, root, "com_target"), c->com_target_w_m, 3);
    read_vec(js_get(&g_doc, root, "com_vel_target"), c->com_vel_target_w_m_s, 3);
    read_vec(js_get(&g_doc, root, "com_acc_target"), c->com_acc_target_w_m_s2, 3);
    get_num(root, "heading_target", &c->heading_target_rad);
    read_vec(js_get(&g_doc, root, "q_ref"), c->q_ref_rad, CB_N_JOINTS);
    read_vec(js_get(&g_doc, root, "orient_target"), c->orient_target_rp_rad, 2);
    int g = js_get(&g_doc, root, "gains");
    if (g >= 0) {
        get_num(g, "kp_xy", &c->kp_com_xy_N_m);
        get_num(g, "kd_xy", &c->kd_com_xy_N_s_m);
        get_num(g, "kp_z", &c->kp_com_z_N_m);
        get_num(g, "kd_z", &c->kd_com_z_N_s_m);
        get_num(g, "kp_yaw", &c->kp_yaw_Nm_rad);
        get_num(g, "kd_yaw", &c->kd_yaw_Nm_s_rad);
        get_num(g, "kp_orient", &c->kp_orient_Nm_rad);
        get_num(g, "kd_orient", &c->kd_orient_Nm_s_rad);
    }
    read_mask(js_get(&g_doc, root, "contacts"), in->contact_active, CB_MAX_CONTACTS);
    read_mask(js_get(&g_doc, root, "joints_active"), in->joint_active, CB_N_JOINTS);
    int fl = js_get(&g_doc, root, "flags");
    if (fl >= 0) {
        c->flags = 0;
        for (int i = 0; i < g_doc.nodes[fl].n_children; ++i) {
            int s = js_at(&g_doc, fl, i);
            int found = 0;
            for (size_t f = 0; f < sizeof k_flags / sizeof k_flags[0]; ++f) {
                if (g_doc.nodes[s].type == JS_STR && !strcmp(g_doc.nodes[s].str, k_flags[f].name)) {
                    c->flags |= k_flags[f].bit;
                    found = 1;
                }
            }
            if (!found) {
                snprintf(err, errn, "unknown flag");
                return -1;
            }
        }
    }
    int ts = js_get(&g_doc, root, "tasks");
    if (ts >= 0) {
        for (int t = 0; t < CB_MAX_TASKS; ++t) {
            c->task[t].active = 0;
        }
        for (int i = 0; i < g_doc.nodes[ts].n_children; ++i) {
            int o = js_at(&g_doc, ts, i);
            double idx = i;
            get_num(o, "index", &idx);
            int t = (int)idx;
            if (t < 0 || t >= CB_MAX_TASKS) {
                snprintf(err, errn, "task index out of range");
                return -1;
            }
            wbc_task_cmd_t *k = &c->task[t];
            k->active = 1;
            read_vec(js_get(&g_doc, o, "target"), k->target_w_m, 3);
            read_vec(js_get(&g_doc, o, "target_vel"), k->target_vel_w_m_s, 3);
            read_vec(js_get(&g_doc, o, "ff"), k->ff_force_w_N, 3);
            get_vec_or_scalar(o, "kp", k->kp_N_m);
            get_vec_or_scalar(o, "kd", k->kd_N_s_m);
        }
    }
    return 0;
}

static void pnum(double v)
{
    if (isfinite(v)) {
        printf("%.17g", v);
    } else {
        printf("null");
    }
}

static void pvec(const char *key, const double *v, int n)
{
    printf(",\"%s\":[", key);
    for (int i = 0; i < n; ++i) {
        if (i) {
            putchar(',');
        }
        pnum(v[i]);
    }
    putchar(']');
}

static void pmask(const char *key, const uint8_t *v, int n)
{
    printf(",\"%s\":[", key);
    for (int i = 0; i < n; ++i) {
        printf(i ? ",%d" : "%d", v[i]);
    }
    putchar(']');
}

static void pmat(const char *key, const double (*v)[3], int n)
{
    printf(",\"%s\":[", key);
    for (int i = 0; i < n; ++i) {
        printf(i ? ",[" : "[");
        for (int j = 0; j < 3; ++j) {
            if (j) {
                putchar(',');
            }
            pnum(v[i][j]);
        }
        putchar(']');
    }
    putchar(']');
}

/* (9)'s G = J_P I(q)^-1 J_P^T (estimator frame) for contact weights w (all preset contacts,
 * J_P = sum w_i J_S,i) over the base attitude and the input's active joints, by the O(n)
 * tree-sparse solve the controller uses */
static void print_inv_inertia(const double *w)
{
    static double work[WBC_KIN_INV_INERTIA_WORK];
    int link[CB_MAX_CONTACTS];
    double pb[CB_MAX_CONTACTS][3], JT[WBC_NDOF][3], Gb[9], T[9], G[9], R[9];
    cb_quat_to_R(g_wbc.est.q_wb, R);
    for (int i = 0; i < g_cfg.n_contacts; ++i) {
        link[i] = g_cfg.contact[i].link;
        wbc_kin_point_b(&g_wbc.kin, link[i], g_cfg.contact[i].p_local_m, pb[i]);
    }
    wbc_kin_jacobian_sum_b(&g_wbc.kin, g_cfg.n_contacts, link, (const double(*)[3])pb, w, 1, JT);
    if (!wbc_kin_inv_inertia_3(&g_wbc.kin, g_in.joint_active, (const double(*)[3])JT, Gb, work)) {
        printf(",\"G_inv_inertia\":null");
        return;
    }
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            T[3 * r + c] = R[3 * r] * Gb[c] + R[3 * r + 1] * Gb[3 + c] + R[3 * r + 2] * Gb[6 + c];
        }
    }
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            G[3 * r + c] =
                T[3 * r] * R[3 * c] + T[3 * r + 1] * R[3 * c + 1] + T[3 * r + 2] * R[3 * c + 2];
        }
    }
    pvec("G_inv_inertia", G, 9);
}

static void print_output(const wbc_output_t *o, int dump_inertia, int dump_jac, const double *w_inv)
{
    printf("{\"t_us\":%lld,\"status\":\"%s\",\"status_code\":%d,\"flags\":%u,\"mode\":\"%s\"",
           (long long)g_in.t_us, cb_status_str(o->status), (int)o->status, (unsigned)o->flags,
           k_modes[o->mode]);
    pvec("tau", o->tau_Nm, CB_N_JOINTS);
    pmask("tau_saturated", o->tau_saturated, CB_N_JOINTS);
    pvec("f_u", o->f_u_N, 3);
    pvec("f_P", o->f_P_N, 3);
    pvec("zmp", o->zmp_w_m, 3);
    pvec("cop", o->cop_w_m, 3);
    printf(",\"T_z\":");
    pnum(o->T_z_Nm);
    pvec("com", o->com_w_m, 3);
    pvec("com_vel", o->com_vel_w_m_s, 3);
    printf(",\"n_contacts\":%d", o->n_contacts_active);
    pmat("f_S", (const double(*)[3])o->f_S_N, g_cfg.n_contacts);
    pmat("contact_pos", (const double(*)[3])o->contact_w_m, g_cfg.n_contacts);
    pmask("pushing", o->contact_pushing, g_cfg.n_contacts);
    pmask("friction_ok", o->contact_friction_ok, g_cfg.n_contacts);
    pmat("f_F", (const double(*)[3])o->f_F_N, CB_MAX_TASKS);
    pmat("task_pos", (const double(*)[3])o->task_w_m, CB_MAX_TASKS);
    pvec("base_moment", o->base_moment_Nm, 3);
    pvec("quat", o->quat_wb, 4);
    pvec("gyro_bias", o->gyro_bias_rad_s, 3);
    pvec("rpy", o->base_rpy_w_rad, 3);
    printf(",\"world_yaw\":");
    pnum(o->world_yaw_rad);
    pvec("origin_est", o->origin_est_m, 3);
    if (dump_inertia || dump_jac) {
        /* debug dumps in the estimator frame (base attitude = quat, no yaw change) */
        static double H[WBC_NDOF * WBC_NDOF], J[3 * WBC_NDOF], work[WBC_KIN_INERTIA_WORK];
        double R[9];
        cb_quat_to_R(g_wbc.est.q_wb, R);
        if (dump_inertia) {
            wbc_kin_inertia(&g_wbc.kin, R, 0, H, work);
            pvec("H", H, WBC_NDOF * WBC_NDOF);
            wbc_kin_inertia(&g_wbc.kin, R, 1, H, work);
            pvec("I_com", H, WBC_NDOF * WBC_NDOF);
        }
        if (dump_jac) {
            printf(",\"J_S\":[");
            for (int i = 0; i < g_cfg.n_contacts; ++i) {
                wbc_kin_jacobian(&g_wbc.kin, R, g_cfg.contact[i].link, g_cfg.contact[i].p_local_m,
                                 1, J);
                printf(i ? ",[" : "[");
                for (int k = 0; k < 3 * WBC_NDOF; ++k) {
                    printf(k ? ",%.17g" : "%.17g", J[k]);
                }
                putchar(']');
            }
            putchar(']');
        }
    }
    if (w_inv) {
        print_inv_inertia(w_inv);
    }
    printf("}\n");
}

int main(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    wbc_config_default(&g_cfg);
    if (wbc_init(&g_wbc, &g_cfg) != CB_OK) {
        fprintf(stderr, "wbc_probe: wbc_init failed\n");
        return 1;
    }
    wbc_input_default(&g_in, &g_cfg);
    g_in.att_override = 1;
    static char line[1 << 20];
    char err[128];
    while (fgets(line, sizeof line, stdin)) {
        size_t n = strlen(line);
        while (n > 0 && (line[n - 1] == '\n' || line[n - 1] == '\r')) {
            line[--n] = '\0';
        }
        if (n == 0) {
            continue;
        }
        int root = js_parse(&g_doc, line);
        if (root < 0 || g_doc.nodes[root].type != JS_OBJ) {
            printf("{\"status\":\"PARSE_ERROR\",\"error\":\"%s\"}\n",
                   root < 0 ? g_doc.err : "expected an object");
            fflush(stdout);
            continue;
        }
        double v;
        if (get_num(root, "reset", &v) && v != 0.0) {
            int64_t t = g_in.t_us;
            wbc_init(&g_wbc, &g_cfg);
            wbc_input_default(&g_in, &g_cfg);
            g_in.att_override = 1;
            g_in.t_us = t;
        }
        err[0] = '\0';
        if (apply_line(root, err, sizeof err) != 0) {
            printf("{\"status\":\"INPUT_ERROR\",\"error\":\"%s\"}\n", err);
            fflush(stdout);
            continue;
        }
        wbc_output_t out;
        wbc_step(&g_wbc, &g_in, &out);
        int di = get_num(root, "dump_inertia", &v) && v != 0.0;
        int dj = get_num(root, "dump_jacobians", &v) && v != 0.0;
        double w_inv[CB_MAX_CONTACTS] = {0.0};
        int wi = read_vec(js_get(&g_doc, root, "dump_inv_inertia"), w_inv, g_cfg.n_contacts);
        print_output(&out, di, dj, wi > 0 ? w_inv : NULL);
        fflush(stdout);
    }
    return 0;
}
