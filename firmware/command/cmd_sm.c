/**
 * @file cmd_sm.c
 * @brief Command validation + mode state machine (see cmd_sm.h for the rules).
 */
#include "cmd_sm.h"

#include <math.h>
#include <string.h>

#include "cb_status.h"
#include "math/cb_hull.h"

/* ---- tables ------------------------------------------------------------------------------ */

/* allowed[from][to] for real modes (IDLE..FAULT); KEEP is resolved before the lookup. */
static const unsigned char allowed[CMD_MODE_COUNT][CMD_MODE_COUNT] = {
    /*               KEEP IDLE HUNG GCOMP BAL FAULT DESCENT */
    /* KEEP    */ {0, 0, 0, 0, 0, 0, 0},
    /* IDLE    */ {0, 1, 1, 1, 0, 1, 0},
    /* HUNG    */ {0, 1, 1, 0, 0, 1, 1},
    /* GCOMP   */ {0, 1, 0, 1, 1, 1, 1},
    /* BALANCE */ {0, 1, 0, 1, 1, 1, 1},
    /* FAULT   */ {0, 1, 0, 0, 0, 1, 0},
    /* DESCENT */ {0, 1, 0, 0, 0, 1, 1},
};

/* Which setpoint groups each (target) mode accepts. */
static const int32_t groups_in_mode[CMD_MODE_COUNT] = {
    0,                               /* KEEP (unused) */
    CMD_SET_GAINS | CMD_SET_DAMPING, /* IDLE: configure before arming */
    CMD_SET_GAINS | CMD_SET_DAMPING, /* GCOMP_HUNG */
    CMD_SET_GAINS | CMD_SET_DAMPING, /* GCOMP */
    CMD_SET_ALL,                     /* BALANCE: CoM target, tasks */
    0,                               /* FAULT: nothing until reset */
    0,                               /* DESCENT: nothing until reset */
};

static const char *const mode_names[CMD_MODE_COUNT] = {"KEEP",    "IDLE",  "GCOMP_HUNG", "GCOMP",
                                                       "BALANCE", "FAULT", "DESCENT"};
static const char *const reason_names[CMD_REASON_COUNT] = {"CMD_OK",
                                                           "CMD_REJ_EMPTY",
                                                           "CMD_REJ_NAN",
                                                           "CMD_REJ_RANGE",
                                                           "CMD_REJ_MODE_UNKNOWN",
                                                           "CMD_REJ_MASK_UNKNOWN",
                                                           "CMD_REJ_TRANSITION",
                                                           "CMD_REJ_NOT_ARMED",
                                                           "CMD_REJ_NO_SUPPORT",
                                                           "CMD_REJ_HULL",
                                                           "CMD_REJ_NOT_IN_MODE",
                                                           "CMD_REJ_STALE_SEQ",
                                                           "CMD_REJ_STALE_TIME",
                                                           "CMD_REJ_AUTH",
                                                           "CMD_REJ_PSTOP",
                                                           "CMD_REJ_SHED"};
static const char *const reason_text[CMD_REASON_COUNT] = {"accepted",
                                                          "empty command (no mode, nothing set)",
                                                          "NaN/Inf",
                                                          "out of range",
                                                          "unknown mode",
                                                          "unknown set_mask bits",
                                                          "transition not allowed",
                                                          "not armed (arm_key)",
                                                          "no support hull",
                                                          "CoM target outside support hull",
                                                          "not accepted in this mode",
                                                          "stale seq",
                                                          "stale t_us",
                                                          "not authenticated",
                                                          "protective stop: re-arm first",
                                                          "shed: over the per-tick budget"};
static const char *const field_names[CMD_FIELD_COUNT] = {"t_us",
                                                         "seq",
                                                         "arm_key",
                                                         "mode",
                                                         "set_mask",
                                                         "com_target_w",
                                                         "kp_com_N_m",
                                                         "kd_com_N_s_m",
                                                         "kp_rot_Nm_rad",
                                                         "kd_rot_Nm_s_rad",
                                                         "damping_Nm_s_rad",
                                                         "task_link",
                                                         "task_pos_w",
                                                         "task_kp_N_m",
                                                         "task_kd_N_s_m",
                                                         "task_force_N",
                                                         "support",
                                                         "nonce",
                                                         "sig"};

const char *cmd_mode_name(int m)
{
    return (m >= 0 && m < CMD_MODE_COUNT) ? mode_names[m] : "UNKNOWN";
}
const char *cmd_reason_name(int r)
{
    return (r >= 0 && r < CMD_REASON_COUNT) ? reason_names[r] : "CMD_REJ_UNKNOWN";
}
const char *cmd_field_name(int f)
{
    return (f >= 0 && f < CMD_FIELD_COUNT) ? field_names[f] : "none";
}

int cmd_transition_allowed(cmd_mode_t from, cmd_mode_t to)
{
    if ((int)from <= CMD_MODE_KEEP || from >= CMD_MODE_COUNT)
        return 0;
    if ((int)to <= CMD_MODE_KEEP || to >= CMD_MODE_COUNT)
        return 0;
    return allowed[from][to];
}

int cmd_mode_actuates(cmd_mode_t m)
{
    return m == CMD_MODE_GCOMP_HUNG || m == CMD_MODE_GCOMP || m == CMD_MODE_BALANCE;
}

int cmd_mode_damps(cmd_mode_t m)
{
    return m == CMD_MODE_DESCENT;
}

cmd_wbc_mode_t cmd_mode_to_wbc(cmd_mode_t m)
{
    switch (m) {
    case CMD_MODE_GCOMP_HUNG: return CMD_WBC_GCOMP_HUNG;
    case CMD_MODE_GCOMP: return CMD_WBC_GCOMP;
    case CMD_MODE_BALANCE: return CMD_WBC_BALANCE;
    default: return CMD_WBC_IDLE; /* IDLE, FAULT (stop), DESCENT, KEEP, garbage */
    }
}

void cmd_limits_default(cmd_limits_t *lim)
{
    /* the limits and their reasons: cmd_limits.def */
#define CMD_LIMIT(field, def, unit, note) lim->field = (def);
#include "cmd_limits.def"
#undef CMD_LIMIT
}

static void setpoints_default(cmd_setpoints_t *sp)
{
    memset(sp, 0, sizeof *sp);
    /* (29) and Section V: horizontal (100, 50), vertical (5000, 500). */
    for (int i = 0; i < 2; i++) {
        sp->kp_com_N_m[i] = 100.0;
        sp->kd_com_N_s_m[i] = 50.0;
    }
    sp->kp_com_N_m[2] = 5000.0;
    sp->kd_com_N_s_m[2] = 500.0;
    for (int i = 0; i < 3; i++) {
        sp->kp_rot_Nm_rad[i] = 500.0;
        sp->kd_rot_Nm_s_rad[i] = 50.0;
    }
    /* (15): legs 2, torso 8 (arms and neck as legs) */
    for (int k = 0; k < CB_N_JOINTS; k++)
        sp->damping_Nm_s_rad[k] = cb_joints[k].cls == CB_JOINT_CLASS_TORSO ? 8.0 : 2.0;
    for (int j = 0; j < CB_MAX_TASKS; j++)
        sp->task_link[j] = -1;
}

int cmd_sm_init(cmd_sm_t *self, const cmd_limits_t *lim, int64_t t_us)
{
    if (!self)
        return CB_ERR_ARG;
    memset(self, 0, sizeof *self);
    if (lim) {
        if (!(lim->com_z_min_m <= lim->com_z_max_m) || !(lim->hull_margin_m >= 0.0) ||
            lim->max_cmd_age_us < 0)
            return CB_ERR_ARG;
        self->lim = *lim;
    } else {
        cmd_limits_default(&self->lim);
    }
    self->mode = CMD_MODE_IDLE;
    self->mode_since_us = t_us;
    setpoints_default(&self->sp);
    return CB_OK;
}

int cmd_sm_fault(cmd_sm_t *self, int64_t t_us)
{
    if (!self)
        return CB_ERR_ARG;
    if (self->mode != CMD_MODE_FAULT) {
        self->mode = CMD_MODE_FAULT;
        self->mode_since_us = t_us;
    }
    return CB_OK;
}

int cmd_sm_descent(cmd_sm_t *self, int64_t t_us)
{
    if (!self)
        return CB_ERR_ARG;
    if (!cmd_mode_actuates(self->mode))
        return 0;
    self->mode = CMD_MODE_DESCENT;
    self->mode_since_us = t_us;
    /* as on any exit from actuation: the CoM target and tasks are forgotten */
    self->sp.valid_mask &= ~(CMD_SET_COM | CMD_SET_TASKS);
    for (int j = 0; j < CB_MAX_TASKS; j++)
        self->sp.task_link[j] = -1;
    return 1;
}

/* ---- support hull ------------------------------------------------------------------------ */
/* The one convex hull of the project: cb_hull_build (firmware/math/cb_hull.h), the hull the
 * WBC clamps the CoP into, so a CoM target is judged against exactly that polygon (Andrew's
 * monotone chain, CCW, duplicates and collinear points dropped: no zero-length edge). */

int cmd_point_in_support(const cmd_support_t *support, double x, double y, double margin_m,
                         double min_area_m2)
{
    if (!support || support->n < 3 || support->n > CB_MAX_CONTACTS)
        return -1;
    double px[CB_MAX_CONTACTS], py[CB_MAX_CONTACTS];
    for (int i = 0; i < support->n; i++) {
        if (!isfinite(support->xy_m[i][0]) || !isfinite(support->xy_m[i][1]))
            return -1;
        px[i] = support->xy_m[i][0];
        py[i] = support->xy_m[i][1];
    }
    cb_hull_t h;
    cb_hull_build(&h, support->n, px, py);
    if (h.n < 3 || h.area_m2 < min_area_m2)
        return -1;
    for (int i = 0; i < h.n; i++) {
        const int j = (i + 1) % h.n;
        const double ex = h.x[j] - h.x[i], ey = h.y[j] - h.y[i];
        /* signed distance of (x, y) to edge i->j, positive inside for a CCW hull */
        const double d = (ex * (y - h.y[i]) - ey * (x - h.x[i])) / hypot(ex, ey);
        if (d < margin_m)
            return 0;
    }
    return 1;
}

/* ---- text (no stdio in firmware) --------------------------------------------------------- */

typedef struct {
    char *buf;
    int len;
} txt_t;

static void put_s(txt_t *t, const char *s)
{
    while (*s && t->len < CMD_TEXT_LEN - 1)
        t->buf[t->len++] = *s++;
    t->buf[t->len] = '\0';
}

static void put_i(txt_t *t, long long v)
{
    char tmp[24];
    int n = 0;
    unsigned long long u = v < 0 ? 0ULL - (unsigned long long)v : (unsigned long long)v;
    do {
        tmp[n++] = (char)('0' + (int)(u % 10ULL));
        u /= 10ULL;
    } while (u && n < (int)sizeof tmp);
    if (v < 0)
        put_s(t, "-");
    while (n > 0) {
        char c[2] = {tmp[--n], '\0'};
        put_s(t, c);
    }
}

/* ---- validation -------------------------------------------------------------------------- */

typedef struct {
    cmd_reason_t reason;
    int status;
    cmd_field_t field;
    int index;
} verdict_t;

static int reject(verdict_t *v, cmd_reason_t r, int status, cmd_field_t f, int index)
{
    v->reason = r;
    v->status = status;
    v->field = f;
    v->index = index;
    return 0;
}

/* First non-finite element of an array, or -1. */
static int first_nonfinite(const double *x, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return i;
    return -1;
}

static int first_outside(const double *x, int n, double lo, double hi)
{
    for (int i = 0; i < n; i++)
        if (!(x[i] >= lo && x[i] <= hi))
            return i;
    return -1;
}

static int check_finite(const cb_command_t *c, verdict_t *v)
{
    struct {
        const double *p;
        int n;
        cmd_field_t f;
    } const arrays[] = {
        {c->com_target_w, 3, CMD_F_COM_TARGET},
        {c->kp_com_N_m, 3, CMD_F_KP_COM},
        {c->kd_com_N_s_m, 3, CMD_F_KD_COM},
        {c->kp_rot_Nm_rad, 3, CMD_F_KP_ROT},
        {c->kd_rot_Nm_s_rad, 3, CMD_F_KD_ROT},
        {c->damping_Nm_s_rad, CB_N_JOINTS, CMD_F_DAMPING},
        {&c->task_pos_w[0][0], 3 * CB_MAX_TASKS, CMD_F_TASK_POS},
        {c->task_kp_N_m, CB_MAX_TASKS, CMD_F_TASK_KP},
        {c->task_kd_N_s_m, CB_MAX_TASKS, CMD_F_TASK_KD},
        {&c->task_force_N[0][0], 3 * CB_MAX_TASKS, CMD_F_TASK_FORCE},
    };
    for (size_t a = 0; a < sizeof arrays / sizeof arrays[0]; a++) {
        int i = first_nonfinite(arrays[a].p, arrays[a].n);
        if (i >= 0)
            return reject(v, CMD_REJ_NAN, CB_ERR_NAN, arrays[a].f, i);
    }
    return 1;
}

#define RANGE(ptr, n, lo, hi, fld)                                                                 \
    do {                                                                                           \
        int i_ = first_outside((ptr), (n), (lo), (hi));                                            \
        if (i_ >= 0)                                                                               \
            return reject(v, CMD_REJ_RANGE, CB_ERR_RANGE, (fld), i_);                              \
    } while (0)

static int check_ranges(const cmd_limits_t *L, const cb_command_t *c, verdict_t *v)
{
    if (c->set_mask & CMD_SET_COM) {
        RANGE(c->com_target_w, 2, -L->com_xy_max_m, L->com_xy_max_m, CMD_F_COM_TARGET);
        if (!(c->com_target_w[2] >= L->com_z_min_m && c->com_target_w[2] <= L->com_z_max_m))
            return reject(v, CMD_REJ_RANGE, CB_ERR_RANGE, CMD_F_COM_TARGET, 2);
    }
    if (c->set_mask & CMD_SET_GAINS) {
        RANGE(c->kp_com_N_m, 3, 0.0, L->kp_com_max_N_m, CMD_F_KP_COM);
        RANGE(c->kd_com_N_s_m, 3, 0.0, L->kd_com_max_N_s_m, CMD_F_KD_COM);
        RANGE(c->kp_rot_Nm_rad, 3, 0.0, L->kp_rot_max_Nm_rad, CMD_F_KP_ROT);
        RANGE(c->kd_rot_Nm_s_rad, 3, 0.0, L->kd_rot_max_Nm_s_rad, CMD_F_KD_ROT);
    }
    if (c->set_mask & CMD_SET_DAMPING)
        RANGE(c->damping_Nm_s_rad, CB_N_JOINTS, 0.0, L->damping_max_Nm_s_rad, CMD_F_DAMPING);
    if (c->set_mask & CMD_SET_TASKS) {
        for (int j = 0; j < CB_MAX_TASKS; j++) {
            int link = c->task_link[j];
            if (link < -1 || link >= CB_N_LINKS)
                return reject(v, CMD_REJ_RANGE, CB_ERR_RANGE, CMD_F_TASK_LINK, j);
            if (link < 0)
                continue;
            int i = first_outside(c->task_pos_w[j], 3, -L->task_pos_max_m, L->task_pos_max_m);
            if (i >= 0)
                return reject(v, CMD_REJ_RANGE, CB_ERR_RANGE, CMD_F_TASK_POS, 3 * j + i);
            if (!(c->task_kp_N_m[j] >= 0.0 && c->task_kp_N_m[j] <= L->task_kp_max_N_m))
                return reject(v, CMD_REJ_RANGE, CB_ERR_RANGE, CMD_F_TASK_KP, j);
            if (!(c->task_kd_N_s_m[j] >= 0.0 && c->task_kd_N_s_m[j] <= L->task_kd_max_N_s_m))
                return reject(v, CMD_REJ_RANGE, CB_ERR_RANGE, CMD_F_TASK_KD, j);
            i = first_outside(c->task_force_N[j], 3, -L->task_force_max_N, L->task_force_max_N);
            if (i >= 0)
                return reject(v, CMD_REJ_RANGE, CB_ERR_RANGE, CMD_F_TASK_FORCE, 3 * j + i);
        }
    }
    return 1;
}

static int has_support(const cmd_sm_t *s, const cmd_support_t *sup)
{
    /* any query point tells a usable hull (0 or 1) from a degenerate one (-1) */
    return sup && cmd_point_in_support(sup, 0.0, 0.0, 0.0, s->lim.hull_min_area_m2) >= 0;
}

/* All checks, no side effects. Returns 1 if valid, else fills v. */
static int validate(const cmd_sm_t *s, const cb_command_t *c, const cmd_support_t *sup,
                    int64_t t_us, cmd_mode_t *target, verdict_t *v)
{
    const cmd_limits_t *L = &s->lim;
    if (c->mode < CMD_MODE_KEEP || c->mode >= CMD_MODE_COUNT)
        return reject(v, CMD_REJ_MODE_UNKNOWN, CB_ERR_RANGE, CMD_F_MODE, -1);
    if (c->set_mask & ~CMD_SET_ALL)
        return reject(v, CMD_REJ_MASK_UNKNOWN, CB_ERR_RANGE, CMD_F_SET_MASK, -1);
    if (c->mode == CMD_MODE_KEEP && c->set_mask == 0)
        return reject(v, CMD_REJ_EMPTY, CB_ERR_ARG, CMD_F_NONE, -1);
    *target = c->mode == CMD_MODE_KEEP ? s->mode : (cmd_mode_t)c->mode;
    /* a plain stop is always honoured */
    if (*target == CMD_MODE_FAULT && c->set_mask == 0)
        return 1;

    if (L->max_cmd_age_us > 0 &&
        (c->t_us < t_us - L->max_cmd_age_us || c->t_us > t_us + L->max_cmd_age_us))
        return reject(v, CMD_REJ_STALE_TIME, CB_ERR_TIMEOUT, CMD_F_T_US, -1);
    if (cmd_mode_actuates(s->mode) && s->have_seq && !cmd_seq_newer(c->seq, s->last_seq))
        return reject(v, CMD_REJ_STALE_SEQ, CB_ERR_FRAME, CMD_F_SEQ, -1);
    if (!check_finite(c, v))
        return 0;
    if (!check_ranges(L, c, v))
        return 0;

    if (*target != s->mode) {
        if (!cmd_transition_allowed(s->mode, *target))
            return reject(v, CMD_REJ_TRANSITION, CB_ERR_STATE, CMD_F_MODE, -1);
        if (!cmd_mode_actuates(s->mode) && cmd_mode_actuates(*target) && c->arm_key != CMD_ARM_KEY)
            return reject(v, CMD_REJ_NOT_ARMED, CB_ERR_STATE, CMD_F_ARM_KEY, -1);
        if ((*target == CMD_MODE_GCOMP || *target == CMD_MODE_BALANCE) && !has_support(s, sup))
            return reject(v, CMD_REJ_NO_SUPPORT, CB_ERR_STATE, CMD_F_SUPPORT, -1);
    }
    int32_t bad = c->set_mask & ~groups_in_mode[*target];
    if (bad) {
        cmd_field_t f = (bad & CMD_SET_COM)       ? CMD_F_COM_TARGET
                        : (bad & CMD_SET_GAINS)   ? CMD_F_KP_COM
                        : (bad & CMD_SET_DAMPING) ? CMD_F_DAMPING
                                                  : CMD_F_TASK_LINK;
        return reject(v, CMD_REJ_NOT_IN_MODE, CB_ERR_STATE, f, -1);
    }
    if (c->set_mask & CMD_SET_COM) {
        int in = sup ? cmd_point_in_support(sup, c->com_target_w[0], c->com_target_w[1],
                                            L->hull_margin_m, L->hull_min_area_m2)
                     : -1;
        if (in < 0)
            return reject(v, CMD_REJ_NO_SUPPORT, CB_ERR_STATE, CMD_F_SUPPORT, -1);
        if (in == 0)
            return reject(v, CMD_REJ_HULL, CB_ERR_RANGE, CMD_F_COM_TARGET, -1);
    }
    return 1;
}

static void apply(cmd_sm_t *s, const cb_command_t *c, cmd_mode_t target, int64_t t_us)
{
    cmd_setpoints_t *sp = &s->sp;
    if (target != s->mode) {
        s->mode = target;
        s->mode_since_us = t_us;
    }
    if (c->set_mask & CMD_SET_COM)
        memcpy(sp->com_target_w, c->com_target_w, sizeof sp->com_target_w);
    if (c->set_mask & CMD_SET_GAINS) {
        memcpy(sp->kp_com_N_m, c->kp_com_N_m, sizeof sp->kp_com_N_m);
        memcpy(sp->kd_com_N_s_m, c->kd_com_N_s_m, sizeof sp->kd_com_N_s_m);
        memcpy(sp->kp_rot_Nm_rad, c->kp_rot_Nm_rad, sizeof sp->kp_rot_Nm_rad);
        memcpy(sp->kd_rot_Nm_s_rad, c->kd_rot_Nm_s_rad, sizeof sp->kd_rot_Nm_s_rad);
    }
    if (c->set_mask & CMD_SET_DAMPING)
        memcpy(sp->damping_Nm_s_rad, c->damping_Nm_s_rad, sizeof sp->damping_Nm_s_rad);
    if (c->set_mask & CMD_SET_TASKS) {
        memcpy(sp->task_link, c->task_link, sizeof sp->task_link);
        memcpy(sp->task_pos_w, c->task_pos_w, sizeof sp->task_pos_w);
        memcpy(sp->task_kp_N_m, c->task_kp_N_m, sizeof sp->task_kp_N_m);
        memcpy(sp->task_kd_N_s_m, c->task_kd_N_s_m, sizeof sp->task_kd_N_s_m);
        memcpy(sp->task_force_N, c->task_force_N, sizeof sp->task_force_N);
    }
    sp->valid_mask |= c->set_mask;
    /* leaving actuation (stop, IDLE) forgets the CoM target and tasks: re-arming must set
     * them again instead of jumping to an old goal */
    if (!cmd_mode_actuates(s->mode)) {
        sp->valid_mask &= ~(CMD_SET_COM | CMD_SET_TASKS);
        for (int j = 0; j < CB_MAX_TASKS; j++)
            sp->task_link[j] = -1;
    }
    s->have_seq = 1;
    s->last_seq = c->seq;
}

int cmd_sm_handle(cmd_sm_t *self, const cb_command_t *in, const cmd_support_t *support,
                  int64_t t_us, cmd_result_t *out)
{
    if (!out)
        return CB_ERR_ARG;
    memset(out, 0, sizeof *out);
    out->field = CMD_F_NONE;
    out->index = -1;
    if (!self || !in) {
        out->status = CB_ERR_ARG;
        out->reason = CMD_REJ_EMPTY;
        txt_t t0 = {out->text, 0};
        put_s(&t0, "rejected: NULL argument");
        return CB_ERR_ARG;
    }
    out->seq = in->seq;
    out->mode_before = self->mode;
    cmd_mode_t target = self->mode;
    verdict_t v = {CMD_OK, CB_OK, CMD_F_NONE, -1};
    int ok = validate(self, in, support, t_us, &target, &v);
    txt_t t = {out->text, 0};
    if (ok) {
        apply(self, in, target, t_us);
        self->n_accepted++;
        out->accepted = 1;
        out->status = CB_OK;
        out->applied_mask = in->set_mask;
        put_s(&t, "accepted: ");
        put_s(&t, cmd_mode_name(out->mode_before));
        if (self->mode != out->mode_before) {
            put_s(&t, " -> ");
            put_s(&t, cmd_mode_name(self->mode));
        }
        if (in->set_mask) {
            put_s(&t, " set_mask=");
            put_i(&t, in->set_mask);
        }
    } else {
        self->n_rejected++;
        out->status = v.status;
        out->reason = v.reason;
        out->field = v.field;
        out->index = v.index;
        put_s(&t, "rejected: ");
        put_s(&t, reason_text[v.reason]);
        if (v.reason == CMD_REJ_TRANSITION || v.reason == CMD_REJ_NOT_ARMED ||
            v.reason == CMD_REJ_NOT_IN_MODE) {
            put_s(&t, " ");
            put_s(&t, cmd_mode_name(self->mode));
            put_s(&t, " -> ");
            put_s(&t, cmd_mode_name(target));
        } else if (v.reason == CMD_REJ_MODE_UNKNOWN) {
            put_s(&t, " ");
            put_i(&t, in->mode);
        }
        if (v.field != CMD_F_NONE) {
            put_s(&t, ": ");
            put_s(&t, cmd_field_name(v.field));
            if (v.index >= 0) {
                put_s(&t, "[");
                put_i(&t, v.index);
                put_s(&t, "]");
            }
        }
    }
    out->mode_after = self->mode;
    out->n_accepted = self->n_accepted;
    out->n_rejected = self->n_rejected;
    return out->status;
}
