/**
 * @file cb_can_fault.c
 * @brief HIL fault shim of the CAN port layer (cb_can_fault.h).
 */
#include "port/can/cb_can_fault.h"

#include <string.h>

_Static_assert(CB_FAULT_MAX <= 64, "bus_off / babble state is per fault");

typedef struct {
    cb_can_frame_t f;
    int64_t release_us;
} held_t;

typedef struct {
    cb_can_port_t *owner; /* NULL: free */
    int bus, node;
    cb_fault_plan_t plan;
    /* can_loss bursts: frames of this port still to drop */
    int burst_left;
    /* can_reorder: one frame held behind the next */
    int have_reorder;
    cb_can_frame_t reorder_f;
    /* can_delay: FIFO */
    held_t q[CB_CAN_FAULT_QUEUE];
    int q_head, q_n;
    int64_t q_last_release_us;
    /* bus_off: 0 before, 1 off reported, 2 restart reported; board_babble: junk frames sent */
    uint8_t busoff_state[CB_FAULT_MAX];
    uint64_t babble_n[CB_FAULT_MAX];
    int tec; /* transmit error counter (ISO 11898-1 fault confinement), for the error frames */
    int in_poll;
    cb_can_fault_counts_t counts;
} shim_t;

static shim_t s_pool[CB_CAN_FAULT_MAX_PORTS];

static int send_hook(cb_can_port_t *p, const cb_can_frame_t *f, int64_t t_us);
static int poll_hook(cb_can_port_t *p, int64_t now_us);
static const cb_can_port_hook_t s_hook = {send_hook, poll_hook};

static shim_t *shim_of(const cb_can_port_t *p)
{
    return p != NULL && p->hook == &s_hook ? (shim_t *)p->hook_ctx : NULL;
}

static int bus_of_ifname(const char *ifname)
{
    for (int b = 0; b < CB_CAN_N_BUSES; ++b) {
        if (strcmp(cb_can_bus_name(b), ifname) == 0) {
            return b;
        }
    }
    return -1;
}

static int kind_is_can(cb_fault_kind_t k)
{
    const cb_fault_kind_info_t *ki = cb_fault_kind_info(k);
    return ki != NULL && ki->layer == CB_FAULT_LAYER_CAN;
}

/* Does fault f act on bus b? (bus target, or the bus of the target joint) */
static int on_bus(const cb_fault_t *f, int bus)
{
    const cb_fault_kind_info_t *ki = cb_fault_kind_info(f->kind);
    if (ki->target == CB_FAULT_TARGET_BUS) {
        return f->target == bus;
    }
    if (ki->target == CB_FAULT_TARGET_JOINT) {
        return cb_can_bus_of_joint(f->target) == bus;
    }
    return 0;
}

int cb_can_port_set_faults(cb_can_port_t *p, const cb_fault_plan_t *plan, int node)
{
    if (p == NULL || plan == NULL ||
        (node != CB_CAN_FAULT_NODE_WBC && node != CB_CAN_FAULT_NODE_BOARDS)) {
        return CB_ERR_ARG;
    }
    cb_can_port_clear_faults(p);
    int any_can = 0;
    for (int i = 0; i < plan->n; ++i) {
        any_can |= kind_is_can(plan->f[i].kind);
    }
    if (!any_can) {
        return CB_OK;
    }
    const int bus = bus_of_ifname(p->ifname);
    if (bus < 0) {
        snprintf(p->errmsg, sizeof p->errmsg,
                 "CAN faults: interface %s is not a CB bus name, cannot place its faults",
                 p->ifname);
        return CB_ERR_ARG;
    }
    int mine = 0;
    for (int i = 0; i < plan->n; ++i) {
        mine |= kind_is_can(plan->f[i].kind) && on_bus(&plan->f[i], bus);
    }
    if (!mine) {
        return CB_OK;
    }
    shim_t *s = NULL;
    for (int k = 0; k < CB_CAN_FAULT_MAX_PORTS && s == NULL; ++k) {
        s = s_pool[k].owner == NULL ? &s_pool[k] : NULL;
    }
    if (s == NULL) {
        snprintf(p->errmsg, sizeof p->errmsg, "CAN faults: more than %d ports with faults",
                 CB_CAN_FAULT_MAX_PORTS);
        return CB_ERR_RANGE;
    }
    memset(s, 0, sizeof *s);
    s->owner = p;
    s->bus = bus;
    s->node = node;
    s->plan = *plan;
    s->q_last_release_us = INT64_MIN;
    p->hook_ctx = s;
    p->hook = &s_hook;
    return CB_OK;
}

void cb_can_port_clear_faults(cb_can_port_t *p)
{
    shim_t *s = shim_of(p);
    if (s != NULL) {
        s->owner = NULL;
        p->hook = NULL;
        p->hook_ctx = NULL;
    }
}

int cb_can_port_has_faults(const cb_can_port_t *p)
{
    return shim_of(p) != NULL;
}

void cb_can_port_fault_counts(const cb_can_port_t *p, cb_can_fault_counts_t *out)
{
    const shim_t *s = shim_of(p);
    if (out == NULL) {
        return;
    }
    if (s == NULL) {
        memset(out, 0, sizeof *out);
    } else {
        *out = s->counts;
    }
}

void cb_can_fault_print(FILE *f, const char *who, const cb_can_port_t *ports, int n)
{
    cb_can_fault_counts_t sum;
    memset(&sum, 0, sizeof sum);
    for (int i = 0; ports != NULL && i < n; ++i) {
        cb_can_fault_counts_t c;
        cb_can_port_fault_counts(&ports[i], &c);
        for (int k = 0; k < CB_FAULT_N_KINDS; ++k) {
            sum.injected[k] += c.injected[k];
        }
        sum.error_frames += c.error_frames;
        sum.queue_full += c.queue_full;
    }
    fprintf(f, "%s: can_faults {", who);
    const char *sep = "";
    for (int k = 1; k < CB_FAULT_N_KINDS; ++k) {
        if (kind_is_can((cb_fault_kind_t)k) && sum.injected[k] > 0) {
            fprintf(f, "%s\"%s\": %llu", sep, cb_fault_kind_info((cb_fault_kind_t)k)->name,
                    (unsigned long long)sum.injected[k]);
            sep = ", ";
        }
    }
    if (sum.error_frames > 0) {
        fprintf(f, "%s\"error_frames\": %llu", sep, (unsigned long long)sum.error_frames);
        sep = ", ";
    }
    if (sum.queue_full > 0) {
        fprintf(f, "%s\"delay_queue_full\": %llu", sep, (unsigned long long)sum.queue_full);
    }
    fprintf(f, "}\n");
}

/* ---- the frame path ---------------------------------------------------------------------- */

/* Draw k of the frame (t_us, id) for fault f: stateless, the same in every run. */
static double draw(const cb_fault_t *f, int64_t t_us, uint32_t id, unsigned k)
{
    const uint64_t key = ((uint64_t)t_us << 11) ^ (id & CB_CAN_SFF_MASK);
    return cb_fault_rand(f, key * 8u + k);
}

/* The first fault of `kind` on this port's bus active at t (window [t0, t1)). */
static const cb_fault_t *active(const shim_t *s, cb_fault_kind_t kind, int64_t t_us)
{
    for (int i = 0; i < s->plan.n; ++i) {
        const cb_fault_t *f = &s->plan.f[i];
        if (f->kind == kind && on_bus(f, s->bus) && t_us >= f->t0_us && t_us < f->t1_us) {
            return f;
        }
    }
    return NULL;
}

/* bus_off extends past its window by recovery_ms */
static int64_t busoff_end_us(const cb_fault_t *f)
{
    if (f->t1_us == INT64_MAX) {
        return INT64_MAX;
    }
    return f->t1_us + (int64_t)(f->p[0] * 1000.0 + 0.5);
}

static int bus_is_off(const shim_t *s, int64_t t_us)
{
    for (int i = 0; i < s->plan.n; ++i) {
        const cb_fault_t *f = &s->plan.f[i];
        if (f->kind == CB_FAULT_BUS_OFF && f->target == s->bus && t_us >= f->t0_us &&
            t_us < busoff_end_us(f)) {
            return 1;
        }
    }
    return 0;
}

static int put(shim_t *s, const cb_can_frame_t *f, int64_t t_us)
{
    const int rc = cb_can_port_send_raw(s->owner, f, t_us);
    if (rc == CB_OK) {
        s->counts.frames_out++;
    }
    return rc;
}

static int put_error(shim_t *s, uint32_t cls, uint8_t d3, int64_t t_us)
{
    cb_can_frame_t e;
    memset(&e, 0, sizeof e);
    e.can_id = CB_CAN_ERR_FLAG | cls;
    e.len = CB_CAN_ERR_DLC;
    e.data[3] = d3;
    if (cls & CB_CAN_ERR_CNT) {
        e.data[6] = (uint8_t)(s->tec > 255 ? 255 : s->tec);
    }
    s->counts.error_frames++;
    return put(s, &e, t_us);
}

/* Last stage: reorder, duplicate, the bus. */
static int emit(shim_t *s, const cb_can_frame_t *f, int64_t t_us)
{
    if (bus_is_off(s, t_us)) { /* a frame released from the delay queue into a dead bus */
        s->counts.injected[CB_FAULT_BUS_OFF]++;
        return CB_OK;
    }
    const cb_fault_t *fr = active(s, CB_FAULT_CAN_REORDER, t_us);
    if (fr != NULL && !s->have_reorder && draw(fr, t_us, f->can_id, 4) < fr->p[0]) {
        s->reorder_f = *f;
        s->have_reorder = 1;
        s->counts.injected[CB_FAULT_CAN_REORDER]++;
        return CB_OK;
    }
    int rc = put(s, f, t_us);
    if (s->tec > 0) {
        s->tec--;
    }
    if (s->have_reorder) { /* the held frame goes right behind this one */
        s->have_reorder = 0;
        const int rc2 = put(s, &s->reorder_f, t_us);
        rc = rc != CB_OK ? rc : rc2;
    }
    const cb_fault_t *fd = active(s, CB_FAULT_CAN_DUPLICATE, t_us);
    if (fd != NULL && draw(fd, t_us, f->can_id, 5) < fd->p[0]) {
        s->counts.injected[CB_FAULT_CAN_DUPLICATE]++;
        const int rc2 = put(s, f, t_us);
        rc = rc != CB_OK ? rc : rc2;
    }
    return rc;
}

static int send_hook(cb_can_port_t *p, const cb_can_frame_t *fin, int64_t t_us)
{
    shim_t *s = shim_of(p);
    if (s == NULL) {
        return cb_can_port_send_raw(p, fin, t_us);
    }
    s->counts.frames_in++;
    const uint32_t id = fin->can_id;
    if (bus_is_off(s, t_us)) {
        s->counts.injected[CB_FAULT_BUS_OFF]++;
        (void)poll_hook(p, t_us); /* reports the bus-off if this is its first tick */
        return CB_OK;
    }
    if (s->node == CB_CAN_FAULT_NODE_BOARDS) {
        for (int i = 0; i < s->plan.n; ++i) {
            const cb_fault_t *f = &s->plan.f[i];
            if (f->kind == CB_FAULT_BOARD_SILENT && t_us >= f->t0_us && t_us < f->t1_us &&
                !(id & (CB_CAN_EFF_FLAG | CB_CAN_ERR_FLAG)) && id == cb_can_state_id(f->target)) {
                s->counts.injected[CB_FAULT_BOARD_SILENT]++;
                return CB_OK;
            }
        }
    }
    const cb_fault_t *fl = active(s, CB_FAULT_CAN_LOSS, t_us);
    if (fl != NULL) {
        if (s->burst_left > 0) {
            s->burst_left--;
            s->counts.injected[CB_FAULT_CAN_LOSS]++;
            return CB_OK;
        }
        const double rate = fl->p[0], burst = fl->p[1] >= 1.0 ? fl->p[1] : 1.0;
        const double start = rate >= 1.0 ? 1.0 : rate / (burst * (1.0 - rate) + rate);
        if (draw(fl, t_us, id, 0) < start) {
            s->burst_left = (int)burst - 1;
            s->counts.injected[CB_FAULT_CAN_LOSS]++;
            return CB_OK;
        }
    } else {
        s->burst_left = 0;
    }
    cb_can_frame_t f = *fin;
    const cb_fault_t *fc = active(s, CB_FAULT_CAN_CORRUPT, t_us);
    if (fc != NULL && f.len > 0 && draw(fc, t_us, id, 1) < fc->p[0]) {
        s->counts.injected[CB_FAULT_CAN_CORRUPT]++;
        if (fc->p[1] >= 0.5) { /* wire CRC error: nobody receives it, every controller reports */
            s->tec += 8;
            return put_error(s, CB_CAN_ERR_PROT | CB_CAN_ERR_BUSERROR | CB_CAN_ERR_CNT,
                             CB_CAN_ERR_PROT_LOC_CRC_SEQ, t_us);
        }
        const int bit = (int)(draw(fc, t_us, id, 2) * (8.0 * f.len));
        f.data[bit >> 3] ^= (uint8_t)(1u << (bit & 7));
    }
    const cb_fault_t *fdl = active(s, CB_FAULT_CAN_DELAY, t_us);
    if (fdl != NULL) {
        const double d_ms = fdl->p[0] + fdl->p[1] * draw(fdl, t_us, id, 3);
        int64_t rel = t_us + (int64_t)(d_ms * 1000.0 + 0.5);
        rel = rel < s->q_last_release_us ? s->q_last_release_us : rel; /* FIFO */
        if (s->q_n >= CB_CAN_FAULT_QUEUE) {
            s->counts.queue_full++;
            return CB_OK;
        }
        held_t *h = &s->q[(s->q_head + s->q_n) % CB_CAN_FAULT_QUEUE];
        h->f = f;
        h->release_us = rel;
        s->q_n++;
        s->q_last_release_us = rel;
        s->counts.injected[CB_FAULT_CAN_DELAY]++;
        return rel <= t_us ? poll_hook(p, t_us) : CB_OK;
    }
    if (s->q_n > 0) { /* delay over: what is still queued goes first (FIFO) */
        (void)poll_hook(p, t_us);
    }
    return emit(s, &f, t_us);
}

/* Junk frame n of a babbling board (joint j): rejected or ignored by every validator. */
static void junk(const cb_fault_t *f, uint64_t n, cb_can_frame_t *out)
{
    static const uint8_t fd_bad_len[] = {8, 16, 20, 24, 32, 48, 64};
    memset(out, 0, sizeof *out);
    const uint64_t key = 128u * n; /* draws key .. key + 66 */
    const double r = cb_fault_rand(f, key);
    const uint32_t id_own = cb_can_state_id(f->target);
    if (r < 1.0 / 3.0) { /* an ID that is no CB frame: 0x000-0x0FF or 0x300-0x7FF */
        const uint32_t v = (uint32_t)(cb_fault_rand(f, key + 1u) * (256.0 + 1280.0));
        out->can_id = v < 256u ? v : 0x300u + (v - 256u);
        out->len = 8;
        out->flags = CB_CAN_FL_FDF | CB_CAN_FL_BRS;
    } else if (r < 2.0 / 3.0) { /* its own state ID as a classic frame */
        out->can_id = id_own;
        out->len = 8;
    } else { /* its own state ID, FD, with a length that is not the state frame's */
        out->can_id = id_own;
        out->len = fd_bad_len[(int)(cb_fault_rand(f, key + 1u) * 7.0) % 7];
        out->flags = CB_CAN_FL_FDF | CB_CAN_FL_BRS;
    }
    for (int i = 0; i < out->len; ++i) {
        out->data[i] = (uint8_t)(cb_fault_rand(f, key + 2u + (uint64_t)i) * 256.0);
    }
}

static int poll_hook(cb_can_port_t *p, int64_t now_us)
{
    shim_t *s = shim_of(p);
    if (s == NULL || s->in_poll) {
        return CB_OK;
    }
    s->in_poll = 1;
    int rc = CB_OK;
    /* bus_off transitions: error frames */
    for (int i = 0; i < s->plan.n; ++i) {
        const cb_fault_t *f = &s->plan.f[i];
        if (f->kind != CB_FAULT_BUS_OFF || f->target != s->bus) {
            continue;
        }
        if (s->busoff_state[i] == 0 && now_us >= f->t0_us && now_us < busoff_end_us(f)) {
            s->busoff_state[i] = 1;
            s->tec = 256;
            const int r = put_error(s, CB_CAN_ERR_BUSOFF, 0, now_us);
            rc = rc != CB_OK ? rc : r;
        } else if (s->busoff_state[i] == 1 && now_us >= busoff_end_us(f)) {
            s->busoff_state[i] = 2;
            s->tec = 0;
            s->have_reorder = 0; /* what was held died with the bus */
            const int r = put_error(s, CB_CAN_ERR_RESTARTED, 0, now_us);
            rc = rc != CB_OK ? rc : r;
        }
    }
    /* delayed frames due */
    while (s->q_n > 0 && s->q[s->q_head].release_us <= now_us) {
        const held_t h = s->q[s->q_head];
        s->q_head = (s->q_head + 1) % CB_CAN_FAULT_QUEUE;
        s->q_n--;
        const int r = emit(s, &h.f, now_us);
        rc = rc != CB_OK ? rc : r;
    }
    if (s->q_n == 0 && active(s, CB_FAULT_CAN_DELAY, now_us) == NULL) {
        s->q_last_release_us = INT64_MIN;
    }
    /* a reordered frame with no successor once its fault is over: let it go */
    if (s->have_reorder && active(s, CB_FAULT_CAN_REORDER, now_us) == NULL) {
        s->have_reorder = 0;
        const int r = put(s, &s->reorder_f, now_us);
        rc = rc != CB_OK ? rc : r;
    }
    /* babbling boards: junk frame n at t0 + n / rate_hz */
    for (int i = 0; s->node == CB_CAN_FAULT_NODE_BOARDS && i < s->plan.n; ++i) {
        const cb_fault_t *f = &s->plan.f[i];
        if (f->kind != CB_FAULT_BOARD_BABBLE || !on_bus(f, s->bus) || now_us < f->t0_us) {
            continue;
        }
        const int64_t until = now_us < f->t1_us ? now_us : f->t1_us - 1;
        const double period_us = 1e6 / f->p[0];
        for (;;) {
            const uint64_t n = s->babble_n[i];
            const int64_t t_n = f->t0_us + (int64_t)((double)n * period_us);
            if (t_n > until) {
                break;
            }
            s->babble_n[i]++;
            if (bus_is_off(s, t_n)) {
                continue;
            }
            cb_can_frame_t j;
            junk(f, n, &j);
            s->counts.injected[CB_FAULT_BOARD_BABBLE]++;
            const int r = put(s, &j, t_n);
            rc = rc != CB_OK ? rc : r;
        }
    }
    s->in_poll = 0;
    return rc;
}
