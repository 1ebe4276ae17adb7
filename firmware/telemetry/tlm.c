/**
 * @file tlm.c
 * @brief Telemetry side thread (see tlm.h). This is the app/port layer: it includes LCM and
 *        pthreads; the control libraries never see it.
 */
#define _GNU_SOURCE /* pthread_timedjoin_np */
#include "tlm.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <lcm/lcm.h>

#include "cb_status.h"

static const char *const channels[TLM_KIND_COUNT] = {TLM_CH_STATE, TLM_CH_WBC,     TLM_CH_JOINTS,
                                                     TLM_CH_TRUTH, TLM_CH_CMD_ACK, TLM_CH_CMD,
                                                     TLM_CH_PUSH,  TLM_CH_FAULT};

const char *tlm_channel(tlm_kind_t kind)
{
    return ((int)kind >= 0 && kind < TLM_KIND_COUNT) ? channels[kind] : NULL;
}

const char *tlm_default_url(void)
{
    const char *e = getenv("LCM_DEFAULT_URL");
    return (e && *e) ? e : TLM_DEFAULT_URL;
}

int tlm_encode(tlm_kind_t kind, const void *msg, uint8_t *buf, int maxlen)
{
    switch (kind) {
    case TLM_STATE: return cblcm_robot_state_encode(buf, 0, maxlen, msg);
    case TLM_WBC: return cblcm_wbc_state_encode(buf, 0, maxlen, msg);
    case TLM_JOINTS: return cblcm_joint_status_encode(buf, 0, maxlen, msg);
    case TLM_TRUTH: return cblcm_truth_encode(buf, 0, maxlen, msg);
    case TLM_CMD_ACK: return cblcm_command_ack_encode(buf, 0, maxlen, msg);
    case TLM_CMD: return cblcm_command_encode(buf, 0, maxlen, msg);
    case TLM_PUSH: return cblcm_push_encode(buf, 0, maxlen, msg);
    case TLM_FAULT: return cblcm_fault_encode(buf, 0, maxlen, msg);
    default: return -1;
    }
}

void tlm_cmd_from_lcm(const cblcm_command *in, cb_command_t *out)
{
    out->t_us = in->t_us;
    out->seq = in->seq;
    out->arm_key = in->arm_key;
    out->mode = in->mode;
    out->set_mask = in->set_mask;
    memcpy(out->com_target_w, in->com_target_w, sizeof out->com_target_w);
    memcpy(out->kp_com_N_m, in->kp_com_N_m, sizeof out->kp_com_N_m);
    memcpy(out->kd_com_N_s_m, in->kd_com_N_s_m, sizeof out->kd_com_N_s_m);
    memcpy(out->kp_rot_Nm_rad, in->kp_rot_Nm_rad, sizeof out->kp_rot_Nm_rad);
    memcpy(out->kd_rot_Nm_s_rad, in->kd_rot_Nm_s_rad, sizeof out->kd_rot_Nm_s_rad);
    memcpy(out->damping_Nm_s_rad, in->damping_Nm_s_rad, sizeof out->damping_Nm_s_rad);
    memcpy(out->task_link, in->task_link, sizeof out->task_link);
    memcpy(out->task_pos_w, in->task_pos_w, sizeof out->task_pos_w);
    memcpy(out->task_kp_N_m, in->task_kp_N_m, sizeof out->task_kp_N_m);
    memcpy(out->task_kd_N_s_m, in->task_kd_N_s_m, sizeof out->task_kd_N_s_m);
    memcpy(out->task_force_N, in->task_force_N, sizeof out->task_force_N);
    out->nonce = in->nonce; /* issue 11: authentication fields (cmd_auth.h) */
    _Static_assert(sizeof out->sig == sizeof in->sig, "command sig size");
    memcpy(out->sig, in->sig, sizeof out->sig);
}

void tlm_ack_from_result(const cmd_result_t *r, int64_t t_us, cblcm_command_ack *out)
{
    memset(out, 0, sizeof *out);
    out->t_us = t_us;
    out->seq = r->seq;
    out->accepted = r->accepted ? 1 : 0;
    out->status = r->status;
    out->reason = (int32_t)r->reason;
    out->field = (int32_t)r->field;
    out->mode_before = (int8_t)r->mode_before;
    out->mode_after = (int8_t)r->mode_after;
    out->n_accepted = r->n_accepted;
    out->n_rejected = r->n_rejected;
    _Static_assert(sizeof out->text == CMD_TEXT_LEN, "ack text size");
    memcpy(out->text, r->text, CMD_TEXT_LEN);
    out->text[CMD_TEXT_LEN - 1] = 0;
}

int tlm_push_result(tlm_t *self, const cmd_result_t *r, int64_t t_us)
{
    cblcm_command_ack ack;
    tlm_ack_from_result(r, t_us, &ack);
    return tlm_push(self, TLM_CMD_ACK, &ack);
}

int tlm_poll_cmd(tlm_t *self, cb_command_t *out)
{
    if (!tlm_queue_pop(&self->in_cmd, &self->poll))
        return 0;
    tlm_cmd_from_lcm(&self->poll.u.cmd, out);
    return 1;
}

int tlm_poll_push(tlm_t *self, cblcm_push *out)
{
    if (!tlm_queue_pop(&self->in_push, &self->poll))
        return 0;
    *out = self->poll.u.push;
    return 1;
}

void tlm_stats(const tlm_t *self, tlm_stats_t *out)
{
    memset(out, 0, sizeof *out);
    out->pushed = tlm_queue_pushed(&self->out);
    out->dropped = tlm_queue_dropped(&self->out);
    out->published = atomic_load(&self->published);
    out->publish_errors = atomic_load(&self->publish_errors);
    out->unsent = atomic_load(&self->unsent);
    out->received = atomic_load(&self->received);
    out->rx_bad = atomic_load(&self->rx_bad);
    out->rx_dropped = atomic_load(&self->rx_dropped);
    out->connects = atomic_load(&self->connects);
    out->connected = atomic_load(&self->connected);
}

/* ---- side thread ------------------------------------------------------------------------- */

static void on_cmd(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    tlm_t *self = user;
    int n = cblcm_command_decode(rbuf->data, 0, (int)rbuf->data_size, &self->rx.u.cmd);
    /* issue 11: python-lcm encodes a `byte sig[32]` left at its default (b"") as 0 bytes, so a
     * client that does not sign (an e-stop) sends a message 32 bytes short: decode it with an
     * all-zero sig (= unsigned; cmd_auth.h accepts only a plain stop so). Side thread only. */
    static uint8_t padded[TLM_MAX_ENCODED];
    const int sig_len = (int)sizeof self->rx.u.cmd.sig;
    if (n < 0 && (int)rbuf->data_size == cblcm_command_encoded_size(&self->rx.u.cmd) - sig_len &&
        (int)rbuf->data_size + sig_len <= (int)sizeof padded) {
        memcpy(padded, rbuf->data, rbuf->data_size);
        memset(padded + rbuf->data_size, 0, (size_t)sig_len);
        n = cblcm_command_decode(padded, 0, (int)rbuf->data_size + sig_len, &self->rx.u.cmd);
    }
    if (n < 0) {
        atomic_fetch_add(&self->rx_bad, 1u);
        return;
    }
    if (tlm_queue_push(&self->in_cmd, TLM_CMD, &self->rx.u.cmd) == CB_OK)
        atomic_fetch_add(&self->received, 1u);
    else
        atomic_fetch_add(&self->rx_dropped, 1u);
}

static void on_push(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    tlm_t *self = user;
    if (cblcm_push_decode(rbuf->data, 0, (int)rbuf->data_size, &self->rx.u.push) < 0) {
        atomic_fetch_add(&self->rx_bad, 1u);
        return;
    }
    if (tlm_queue_push(&self->in_push, TLM_PUSH, &self->rx.u.push) == CB_OK)
        atomic_fetch_add(&self->received, 1u);
    else
        atomic_fetch_add(&self->rx_dropped, 1u);
}

static lcm_t *connect_lcm(tlm_t *self)
{
    lcm_t *lcm = lcm_create(self->url);
    if (!lcm)
        return NULL;
    /* liblcm 1.3.1's tcpq returns an instance with no socket when the hub is down (and
     * FD_SET(-1) aborts later in lcm_handle_timeout): treat that as not connected */
    if (lcm_get_fileno(lcm) < 0) {
        lcm_destroy(lcm);
        return NULL;
    }
    if (self->flags & TLM_RX_CMD)
        lcm_subscribe(lcm, TLM_CH_CMD, on_cmd, self);
    if (self->flags & TLM_RX_PUSH)
        lcm_subscribe(lcm, TLM_CH_PUSH, on_push, self);
    atomic_fetch_add(&self->connects, 1u);
    atomic_store(&self->connected, 1);
    return lcm;
}

static void log_ack(const cblcm_command_ack *a)
{
    fprintf(stderr, "cb_tlm: t=%lld us CB_CMD seq %d %s (status %d reason %d): %s\n",
            (long long)a->t_us, a->seq, a->accepted ? "ACCEPTED" : "REJECTED", a->status, a->reason,
            (const char *)a->text);
}

/* Publish (or count as unsent) everything in the out ring; returns messages handled. */
static int drain(tlm_t *self, lcm_t *lcm)
{
    int n = 0;
    while (tlm_queue_pop(&self->out, &self->pop)) {
        n++;
        tlm_kind_t k = (tlm_kind_t)self->pop.kind;
        if (k == TLM_CMD_ACK && !(self->flags & TLM_QUIET))
            log_ack(&self->pop.u.ack);
        if (!lcm) {
            atomic_fetch_add(&self->unsent, 1u);
            continue;
        }
        int len = tlm_encode(k, &self->pop.u, self->enc, (int)sizeof self->enc);
        if (len < 0 || lcm_publish(lcm, channels[k], self->enc, (unsigned)len) != 0)
            atomic_fetch_add(&self->publish_errors, 1u);
        else
            atomic_fetch_add(&self->published, 1u);
    }
    return n;
}

static void sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static void *side_thread(void *arg)
{
    tlm_t *self = arg;
    /* a hub that goes away must not kill the process with SIGPIPE: keep it pending on this
     * thread (send() then fails with EPIPE and is counted as a publish error) */
    sigset_t pipe_set;
    sigemptyset(&pipe_set);
    sigaddset(&pipe_set, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe_set, NULL);
    lcm_t *lcm = connect_lcm(self);
    int64_t retry_ms = 0;
    while (atomic_load(&self->run)) {
        if (!lcm) {
            drain(self, NULL);
            sleep_ms(10);
            retry_ms += 10;
            if (retry_ms >= TLM_RECONNECT_MS) {
                retry_ms = 0;
                lcm = connect_lcm(self);
            }
            continue;
        }
        int n = drain(self, lcm);
        /* receive; wait up to 1 ms when there was nothing to publish */
        int rc = lcm_get_fileno(lcm) < 0 ? -1 : lcm_handle_timeout(lcm, n ? 0 : 1);
        if (rc < 0) {
            /* provider failed (hub gone): drop the instance and reconnect later */
            lcm_destroy(lcm);
            lcm = NULL;
            atomic_store(&self->connected, 0);
        }
    }
    drain(self, lcm); /* flush */
    if (lcm)
        lcm_destroy(lcm);
    atomic_store(&self->connected, 0);
    return NULL;
}

int tlm_start(tlm_t *self, const char *url, unsigned flags)
{
    if (!self)
        return CB_ERR_ARG;
    if (!url)
        url = tlm_default_url();
    if (strlen(url) >= sizeof self->url)
        return CB_ERR_ARG;
    tlm_queue_init(&self->out);
    tlm_queue_init(&self->in_cmd);
    tlm_queue_init(&self->in_push);
    strcpy(self->url, url);
    self->flags = flags;
    atomic_store(&self->published, 0u);
    atomic_store(&self->publish_errors, 0u);
    atomic_store(&self->unsent, 0u);
    atomic_store(&self->received, 0u);
    atomic_store(&self->rx_bad, 0u);
    atomic_store(&self->rx_dropped, 0u);
    atomic_store(&self->connects, 0u);
    atomic_store(&self->connected, 0);
    atomic_store(&self->run, 1);
    if (pthread_create(&self->thread, NULL, side_thread, self) != 0) {
        atomic_store(&self->run, 0);
        return CB_ERR_IO;
    }
    atomic_store(&self->started, 1);
    fprintf(stderr, "cb_tlm: LCM telemetry on %s\n", self->url);
    return CB_OK;
}

int tlm_stop(tlm_t *self)
{
    if (!self || !atomic_load(&self->started))
        return CB_OK;
    atomic_store(&self->run, 0);
    atomic_store(&self->started, 0);
    /* bounded: a hub that stopped reading keeps the side thread blocked in send(); then we
     * leave it (it only touches *self, which outlives it) instead of hanging the shutdown */
    struct timespec dl;
    clock_gettime(CLOCK_REALTIME, &dl);
    dl.tv_sec += TLM_STOP_TIMEOUT_MS / 1000;
    dl.tv_nsec += (long)(TLM_STOP_TIMEOUT_MS % 1000) * 1000000L;
    if (dl.tv_nsec >= 1000000000L) {
        dl.tv_sec++;
        dl.tv_nsec -= 1000000000L;
    }
    if (pthread_timedjoin_np(self->thread, NULL, &dl) != 0) {
        pthread_detach(self->thread);
        fprintf(stderr, "cb_tlm: side thread still blocked after %d ms (hub not reading?)\n",
                TLM_STOP_TIMEOUT_MS);
        return CB_ERR_TIMEOUT;
    }
    return CB_OK;
}
