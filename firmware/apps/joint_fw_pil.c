/* cb_joint_fw --pil DIR --pil-board NAME: the bridge of one joint board image in QEMU (docs/mcu.md
 * "Processor in the loop"). The board's bus frames are queued here instead of reaching its
 * jboard; at its step the tick goes to the image (time, the wiring's sample, the frames) and
 * its answer comes back (valve current, diagnostics, every 5th tick the state frame), so the
 * lockstep tick is acknowledged only after the image's tick. The other 33 boards run as usual.
 * Figures at exit (DIR/pil_joint.json): instructions per tick (p50 / p99 / max), overruns of
 * the 200 us period in the image's clock, wall time of a tick's round trip. */
#include "apps/joint_fw_pil.h"

#include <stdio.h>
#include <string.h>

#include "apps/joint_pil.h"
#include "apps/pil_host.h"

static struct {
    pil_chan_t ch;
    int joint;
    uint64_t overruns, frames_dropped;
    pil_hist_t insn, wall;
} s_pil;
static joint_pil_tick_t s_t;
static joint_pil_reply_t s_r;

int joint_fw_pil_open(const char *dir, int joint)
{
    s_pil.insn.bin_w = 40.0;
    s_pil.wall.bin_w = 1.0;
    s_pil.joint = joint;
    if (pil_chan_open(&s_pil.ch, dir, "cb_joint_fw", "the joint image (QEMU)", "qemu_joint.log") !=
        0) {
        return 3;
    }
    const joint_pil_cfg_t c = {JOINT_PIL_MAGIC_CFG,       sizeof c, joint, sizeof(joint_pil_tick_t),
                               sizeof(joint_pil_reply_t), 0};
    if (pil_chan_write(&s_pil.ch, &c, sizeof c) != 0) {
        return 3;
    }
    fprintf(stderr, "cb_joint_fw: --pil: %s is the joint image in QEMU (%s)\n",
            cb_joints[joint].name, dir);
    return 0;
}

void joint_fw_pil_frame(const cb_can_frame_t *f, int64_t t_us)
{
    if (s_t.n_frames >= JOINT_PIL_MAX_FRAMES) {
        s_pil.frames_dropped++; /* more than the message holds: the board's FIFO overflows */
        return;
    }
    s_t.frame[s_t.n_frames].t_us = t_us;
    s_t.frame[s_t.n_frames++].f = *f;
}

int joint_fw_pil_tick(jboard_t *b, uint64_t lockstep_tick, int64_t now_us,
                      const jboard_sensors_t *s, cb_can_frame_t *state, int *have_state)
{
    s_t.magic = JOINT_PIL_MAGIC_TICK;
    s_t.len = sizeof s_t;
    s_t.lockstep_tick = lockstep_tick;
    s_t.now_us = now_us;
    s_t.s.encoder_counts = s->encoder_counts;
    s_t.s.rod_force_N = s->rod_force_N;
    s_t.s.p_a_Pa = s->p_a_Pa;
    s_t.s.p_b_Pa = s->p_b_Pa;
    s_t.s.has_pressure = s->has_pressure;
    const double t0 = pil_mono_s();
    char what[64];
    snprintf(what, sizeof what, "tick %llu (t=%.4f s)", (unsigned long long)lockstep_tick,
             now_us * 1e-6);
    const int rc = pil_chan_write(&s_pil.ch, &s_t, sizeof s_t) != 0 ||
                           pil_chan_read(&s_pil.ch, &s_r, sizeof s_r, what) != 0
                       ? -1
                       : 0;
    s_t.n_frames = 0;
    if (rc != 0) {
        return -1;
    }
    if (s_r.magic != JOINT_PIL_MAGIC_REPLY || s_r.len != sizeof s_r) {
        fprintf(stderr, "cb_joint_fw: --pil: the joint image's reply to %s is malformed\n", what);
        return -1;
    }
    pil_hist_add(&s_pil.wall, (pil_mono_s() - t0) * 1e6);
    pil_hist_add(&s_pil.insn, s_r.cost_insn);
    s_pil.overruns += s_r.overruns;
    const cb_board_joint_out_t *o = &s_r.out;
    b->out.valve_current_A = o->valve_current_A;
    b->out.q_rad = o->q_rad;
    b->out.dq_rad_s = o->dq_rad_s;
    b->out.tau_meas_Nm = o->tau_meas_Nm;
    b->out.force_des_N = o->force_des_N;
    b->out.force_meas_N = o->force_meas_N;
    b->out.faults = o->faults;
    b->out.flags = o->flags;
    b->out.active = o->active;
    b->rx.stats.accepted = o->rx_accepted;
    b->rx.stats.rejected_total = o->rx_rejected;
    b->rx.stats.ignored = o->rx_ignored;
    *have_state = s_r.n_tx == 1;
    if (*have_state) {
        *state = s_r.tx;
    }
    return 0;
}

void joint_fw_pil_close(const char *run_dir)
{
    pil_chan_close(&s_pil.ch, JOINT_PIL_MAGIC_STOP);
    char hi[2][160];
    pil_hist_json(&s_pil.insn, hi[0], sizeof hi[0]);
    pil_hist_json(&s_pil.wall, hi[1], sizeof hi[1]);
    char js[600];
    snprintf(js, sizeof js,
             "{\"image\": \"joint\", \"board\": \"%s\", \"ticks\": %llu, \"insn_per_tick\": %s, "
             "\"overruns\": %llu, \"frames_dropped\": %llu, \"tick_wall_us\": %s}",
             s_pil.joint >= 0 ? cb_joints[s_pil.joint].name : "?", (unsigned long long)s_pil.insn.n,
             hi[0], (unsigned long long)s_pil.overruns, (unsigned long long)s_pil.frames_dropped,
             hi[1]);
    fprintf(stderr, "cb_joint_fw: pil %s\n", js);
    if (run_dir != NULL) {
        char path[600];
        snprintf(path, sizeof path, "%s/pil_joint.json", run_dir);
        FILE *f = fopen(path, "w");
        if (f != NULL) {
            fprintf(f, "%s\n", js);
            fclose(f);
        }
    }
}
