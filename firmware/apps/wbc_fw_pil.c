/* cb_wbc_fw --pil DIR: the HIL bridge of the WBC board image in QEMU (docs/mcu.md "Processor
 * in the loop"). The HIL port stays as it is (the five CAN ports, the lockstep wiring, LCM
 * telemetry, the scenario's signed operator commands, CB_FAULT + faults_wbc.jsonl); in place of
 * calling wbc_board itself, each tick goes to the image over the channel of wbc_pil.h
 * (DIR/pil_to_image, DIR/pil_from_image, named pipes made by tools/hil/run.py, which also
 * starts and owns QEMU) and the image's answer comes back: its CAN frames go out on the
 * ports, its fault reports to cb_board_wbc_fault, its command results to the acks, and its
 * state (wbc_input_t, wbc_output_t, mode, counters, joint states) into g_fw.b, the mirror the
 * telemetry reads. The lockstep tick is acknowledged only after the image's reply: the
 * emulator does not advance while the image computes.
 *
 * Measured (DIR/pil.json at exit): the image's instructions per tick (p50 / p99 / max, from its
 * SysTick counter under -icount shift=0), its overruns of the 1 ms period in its own clock,
 * the wall time of each tick's round trip through QEMU, and of an empty round trip (ECHO,
 * 200 at start: what the channel itself costs). */
#include <stdio.h>
#include <string.h>

#include "apps/wbc_fw.h"
#include "apps/wbc_fw_pil.h"
#include "apps/pil_host.h"
#include "apps/wbc_pil.h"

static struct {
    pil_chan_t ch;
    wbc_board_config_t cfg;
    uint8_t key[CMD_AUTH_KEY_LEN];
    uint64_t overruns, faults_lost, cmds_dropped;
    pil_hist_t insn, step_insn, wall, echo;
} s_pil;
static cm_pil_tick_t s_t;
static cm_pil_reply_t s_r;

void wbc_fw_pil_keep_config(const wbc_board_config_t *cfg)
{
    s_pil.cfg = *cfg;
    if (cfg->key != NULL) {
        memcpy(s_pil.key, cfg->key, sizeof s_pil.key);
    }
}

int wbc_fw_pil_check(int posbal)
{
    const char *why = NULL;
    if (posbal) {
        why = "the position-based baseline (\"controller\": \"position\")";
    } else if (s_pil.cfg.wbc.comest.enable) {
        why = "the CoM / mass estimator (\"com_estimator\")";
    } else if (g_fw.opf.n_ops > 0) {
        why = "injected operator faults";
    } else if (g_fw.script.n_traj > 0 || g_fw.script.n_known > 0 || g_fw.script.n_orient > 0) {
        why = "scripted trajectories, known forces or orientation tasks";
    }
    for (int i = 0; why == NULL && i < g_fw.script.n_cmds; ++i) {
        if (g_fw.script.cmd[i].task >= 0) {
            why = "scripted hand / foot tasks";
        }
    }
    for (int i = 0; why == NULL && i < g_fw.plan.n; ++i) {
        if (g_fw.plan.f[i].kind == CB_FAULT_WBC_OVERRUN ||
            g_fw.plan.f[i].kind == CB_FAULT_WBC_DIE) {
            why = "the WBC's own compute faults (wbc_overrun, wbc_die)";
        }
    }
    if (why != NULL) {
        fprintf(stderr,
                "cb_wbc_fw: --pil: this scenario uses %s, which the WBC image in the loop does not "
                "carry yet (docs/mcu.md \"Processor in the loop\"); run it without PIL\n",
                why);
        return 2;
    }
    return 0;
}

int wbc_fw_pil_open(const char *dir)
{
    s_pil.insn.bin_w = s_pil.step_insn.bin_w = 40.0; /* the counter's resolution */
    s_pil.wall.bin_w = s_pil.echo.bin_w = 1.0;       /* us */
    if (pil_chan_open(&s_pil.ch, dir, "cb_wbc_fw", "the WBC image (QEMU)", "qemu_wbc.log") != 0) {
        return 3;
    }
    static cm_pil_cfg_t c;
    memset(&c, 0, sizeof c);
    c.magic = CM_PIL_MAGIC_CFG;
    c.len = sizeof c;
    c.nonce = s_pil.cfg.nonce;
    c.heartbeat_timeout_us = s_pil.cfg.heartbeat_timeout_us;
    c.cmd_flags = s_pil.cfg.cmd_flags;
    c.have_key = s_pil.cfg.key != NULL;
    c.tick_len = sizeof(cm_pil_tick_t);
    c.reply_len = sizeof(cm_pil_reply_t);
    memcpy(c.key, s_pil.key, sizeof c.key);
    if (cm_wbc_pack_in_hdr(&s_pil.cfg.wbc, c.wbc_cfg) != 0) {
        fprintf(stderr, "cb_wbc_fw: --pil: wbc_config_t packing failed (format bug)\n");
        return 3;
    }
    const int wrc = pil_chan_write(&s_pil.ch, &c, sizeof c);
    memset(&c, 0, sizeof c);
    memset(s_pil.key, 0, sizeof s_pil.key);
    if (wrc != 0) {
        return 3;
    }
    /* the channel's own round trip: ECHO, answered by the image before any computation */
    for (int i = 0; i < 200; ++i) {
        const uint32_t e[2] = {CM_PIL_MAGIC_ECHO, 8};
        uint32_t back[2];
        const double t0 = pil_mono_s();
        if (pil_chan_write(&s_pil.ch, e, sizeof e) != 0 ||
            pil_chan_read(&s_pil.ch, back, sizeof back, "the start-up echo") != 0) {
            return 3;
        }
        if (back[0] != CM_PIL_MAGIC_REPLY || back[1] != sizeof back) {
            fprintf(stderr, "cb_wbc_fw: --pil: the image answered the echo with garbage\n");
            return 3;
        }
        pil_hist_add(&s_pil.echo, (pil_mono_s() - t0) * 1e6);
    }
    fprintf(stderr,
            "cb_wbc_fw: --pil: WBC image connected through %s; echo round trip p50 %.0f us, "
            "max %.0f us\n",
            dir, pil_hist_q(&s_pil.echo, 0.5), s_pil.echo.max);
    return 0;
}

/* The tick's operator commands for the image: the timeline (signed here as the operator
 * does), then live LCM commands (the image applies the per-tick budget). */
static void gather_commands(int64_t now_us)
{
    cmd_auth_t *auth = &g_fw.b.auth; /* the mirror: the image's nonce and last seq */
    cb_command_t c;
    while (s_t.n_cmds < CM_PIL_MAX_CMDS && op_script_due(&g_fw.script, now_us, &g_fw.b.out, &c)) {
        op_faults_sign(&g_fw.opf, auth, &c);
        auth->have_seq = 1; /* the next one of this tick must be newer still */
        auth->last_seq = c.seq;
        s_t.cmd[s_t.n_cmds].source = CM_PIL_SRC_SCRIPT;
        s_t.cmd[s_t.n_cmds++].c = c;
    }
    for (int k = 0; k < TLM_QUEUE_LEN && tlm_poll_cmd(&g_fw.tlm, &c); ++k) {
        if (s_t.n_cmds < CM_PIL_MAX_CMDS) {
            s_t.cmd[s_t.n_cmds].source = CM_PIL_SRC_LIVE;
            s_t.cmd[s_t.n_cmds++].c = c;
        } else {
            s_pil.cmds_dropped++; /* beyond what the image could verify this tick: shed */
        }
    }
}

/* The image's answer -> the ports, the fault log, the acks, the mirror. */
static void apply_reply(int64_t now_us)
{
    wbc_board_t *b = &g_fw.b;
    for (uint32_t k = 0; k < s_r.n_tx && k < CM_PIL_MAX_TX; ++k) {
        cb_board_wbc_can_send((int)s_r.tx[k].bus, &s_r.tx[k].f, s_r.tx[k].t_us);
    }
    b->sm.mode = (cmd_mode_t)s_r.mode;
    b->sm.n_accepted = s_r.n_accepted;
    b->sm.n_rejected = s_r.n_rejected;
    b->auth.have_seq = s_r.have_seq;
    b->auth.last_seq = s_r.last_seq;
    b->auth.st = s_r.auth_st;
    b->auth.st.shed += (uint32_t)s_pil.cmds_dropped;
    b->nan_can = s_r.nan_can;
    for (int k = 0; k < CB_CAN_N_BUSES; ++k) {
        b->rx[k].stats.rejected_total = s_r.rx_rejected[k];
    }
    b->in = s_r.in;
    b->out = s_r.out;
    memcpy(b->joint, s_r.joint, sizeof b->joint);
    for (uint32_t k = 0; k < s_r.n_faults && k < CM_PIL_MAX_FAULTS; ++k) {
        const cm_pil_fault_t *o = &s_r.fault[k];
        cb_board_wbc_fault_t f;
        memset(&f, 0, sizeof f);
        f.t_us = o->t_us;
        f.seq = o->seq;
        f.kind = o->kind;
        f.target = o->target;
        f.reaction = o->reaction;
        f.mode = o->mode;
        f.latency_us = o->latency_us;
        f.detail = o->detail;
        f.target_name = o->target_name;
        f.msg = (cb_wbc_msg_t)o->msg;
        f.text = o->text;
        f.i[0] = o->i[0];
        f.i[1] = o->i[1];
        memcpy(f.d, o->d, sizeof f.d);
        f.s[0] = o->s0;
        f.s[1] = o->s1;
        cb_board_wbc_fault(&f);
    }
    if (s_r.faults_lost) {
        s_pil.faults_lost += s_r.faults_lost;
        fprintf(stderr, "cb_wbc_fw: --pil: t=%.4f s %u fault reports did not fit the reply\n",
                now_us * 1e-6, s_r.faults_lost);
    }
    for (uint32_t k = 0; k < s_r.n_results && k < CM_PIL_MAX_CMDS; ++k) {
        const cm_pil_result_t *o = &s_r.result[k];
        if (o->kind == CM_PIL_RES_SHED) {
            cb_command_t c;
            memset(&c, 0, sizeof c);
            c.seq = o->cmd_seq;
            wbc_fw_shed_ack(&c, now_us);
        } else {
            (void)wbc_fw_ack(o->cmd_seq, o->verdict, &o->r, now_us); /* CB_FAULT: the image's */
        }
    }
}

int wbc_fw_pil_tick(int64_t now_us, uint64_t lockstep_tick, uint32_t seq, uint32_t flags,
                    uint32_t *step_insn)
{
    s_t.magic = CM_PIL_MAGIC_TICK;
    s_t.len = sizeof s_t;
    s_t.tick = seq;
    s_t.flags = flags;
    s_t.now_us = now_us;
    s_t.lockstep_tick = (int64_t)lockstep_tick;
    cb_board_wbc_sample(&s_t.sens);
    s_t.n_frames = 0;
    s_t.n_cmds = 0;
    for (int bus = 0; bus < CB_CAN_N_BUSES; ++bus) {
        cm_pil_frame_t *fr;
        while (s_t.n_frames < CM_PIL_MAX_FRAMES) {
            fr = &s_t.frame[s_t.n_frames];
            if (cb_can_port_recv(&g_fw.port[bus], &fr->f, &fr->t_us) != 1) {
                break;
            }
            fr->bus = (uint32_t)bus;
            fr->pad = 0;
            s_t.n_frames++;
        }
    }
    if (flags & CM_PIL_TICK_COMMANDS) {
        gather_commands(now_us);
    }
    const double t0 = pil_mono_s();
    char what[64];
    snprintf(what, sizeof what, "tick %u (t=%.3f s)", seq, now_us * 1e-6);
    if (pil_chan_write(&s_pil.ch, &s_t, sizeof s_t) != 0 ||
        pil_chan_read(&s_pil.ch, &s_r, sizeof s_r, what) != 0) {
        return -1;
    }
    pil_hist_add(&s_pil.wall, (pil_mono_s() - t0) * 1e6);
    if (s_r.magic != CM_PIL_MAGIC_REPLY || s_r.len != sizeof s_r || s_r.tick != seq) {
        fprintf(stderr, "cb_wbc_fw: --pil: the image's reply to tick %u is malformed\n", seq);
        return -1;
    }
    pil_hist_add(&s_pil.insn, s_r.cost_insn);
    pil_hist_add(&s_pil.step_insn, s_r.cost_step);
    s_pil.overruns += s_r.overruns;
    *step_insn = s_r.cost_step;
    apply_reply(now_us);
    return 0;
}

void wbc_fw_pil_close(const char *run_dir)
{
    pil_chan_close(&s_pil.ch, CM_PIL_MAGIC_STOP);
    char hi[4][160];
    pil_hist_json(&s_pil.insn, hi[0], sizeof hi[0]);
    pil_hist_json(&s_pil.step_insn, hi[1], sizeof hi[1]);
    pil_hist_json(&s_pil.wall, hi[2], sizeof hi[2]);
    pil_hist_json(&s_pil.echo, hi[3], sizeof hi[3]);
    char js[1400];
    snprintf(js, sizeof js,
             "{\"image\": \"wbc\", \"ticks\": %llu, \"insn_per_tick\": %s, \"wbc_step_insn\": %s, "
             "\"overruns\": %llu, \"faults_lost\": %llu, \"cmds_shed_bridge\": %llu, "
             "\"tick_wall_us\": %s, \"echo_wall_us\": %s, \"echo_n\": %llu, "
             "\"tick_bytes\": {\"to_image\": %zu, \"from_image\": %zu}}",
             (unsigned long long)s_pil.insn.n, hi[0], hi[1], (unsigned long long)s_pil.overruns,
             (unsigned long long)s_pil.faults_lost, (unsigned long long)s_pil.cmds_dropped, hi[2],
             hi[3], (unsigned long long)s_pil.echo.n, sizeof(cm_pil_tick_t),
             sizeof(cm_pil_reply_t));
    fprintf(stderr, "cb_wbc_fw: pil %s\n", js);
    if (run_dir != NULL) {
        char path[600];
        snprintf(path, sizeof path, "%s/pil.json", run_dir);
        FILE *f = fopen(path, "w");
        if (f != NULL) {
            fprintf(f, "%s\n", js);
            fclose(f);
        }
    }
}
