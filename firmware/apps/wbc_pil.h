/**
 * @file wbc_pil.h
 * @brief Processor in the loop (docs/mcu.md "Processor in the loop"): the byte channel between
 *        the bare-metal WBC board image in QEMU (firmware/apps/wbc_pil_board.c) and its HIL
 *        bridge (cb_wbc_fw --pil, firmware/apps/wbc_fw_pil.c).
 *
 * Transport: two named pipes (FIFOs) the image opens with ARM semihosting (SYS_OPEN / SYS_READ
 * / SYS_WRITE): `to_image` (host -> image) and `from_image` (image -> host). A semihosting call
 * is one instruction for the guest and blocks the vCPU while the host is not ready, so under
 * `-icount shift=0` the image's clock advances only by the instructions it executes: lockstep
 * and deterministic image time for free.
 *
 * Messages (fixed-size structs of fixed-width fields, the same layout on x86-64 and ARM EABI
 * with -fno-short-enums; the sizes are asserted below so a mismatch stops both builds):
 *   host -> image: one cm_pil_cfg_t at start; then per WBC tick one cm_pil_tick_t (magic TICK:
 *   time, sensor sample, the CAN frames received on the five buses, operator commands), or
 *   ECHO (answered at once, the channel's own round trip) or STOP (the image halts);
 *   image -> host: one cm_pil_reply_t per TICK / ECHO (CAN frames to send, fault reports,
 *   command results, and the board state the bridge mirrors for telemetry: wbc_input_t
 *   and wbc_output_t as they are: their sizes are asserted equal on every target in
 *   cm_wbc_replay.h; mode, counters, joint states).
 */
#ifndef WBC_PIL_H
#define WBC_PIL_H

#include <stddef.h>
#include <stdint.h>

#include "can/cb_can_frames.h"
#include "command/cmd_auth.h"
#include "command/cmd_sm.h"
#include "port/cb_board_wbc.h"
#include "replay/cm_wbc_replay.h"
#include "wbc_board/wbc_board.h"

#define CM_PIL_MAGIC_CFG 0x31474643u   /* "CFG1" */
#define CM_PIL_MAGIC_TICK 0x314B4954u  /* "TIK1" */
#define CM_PIL_MAGIC_ECHO 0x4F484345u  /* "ECHO" */
#define CM_PIL_MAGIC_STOP 0x504F5453u  /* "STOP" */
#define CM_PIL_MAGIC_REPLY 0x31504552u /* "REP1" */

#define CM_PIL_MAX_FRAMES 96 /**< received frames per tick, all buses (34 state frames / tick) */
#define CM_PIL_MAX_CMDS 20   /**< operator commands per tick (CMD_AUTH_MAX_VERIFY_PER_TICK + 4) */
#define CM_PIL_MAX_TX 16     /**< frames the image sends per tick (one per bus) */
#define CM_PIL_MAX_FAULTS 48 /**< fault reports per tick (a whole bus silent: 7) */

/** Tick flags. */
enum {
    CM_PIL_TICK_STARTUP_DONE = 1u << 0, /**< health checks on (the boards have reported) */
    CM_PIL_TICK_COMMANDS = 1u << 1,     /**< operator commands this tick (not the first) */
};
/** Command sources: the scenario timeline (all handled) and live LCM (the per-tick budget). */
enum { CM_PIL_SRC_SCRIPT = 0, CM_PIL_SRC_LIVE = 1 };
/** cm_pil_result_t.kind */
enum {
    CM_PIL_RES_HANDLED = 0, /**< wbc_board_command ran: verdict, r */
    CM_PIL_RES_SHED = 1,    /**< authenticated but over the tick's budget: the host acks "shed" */
};

#define CM_PIL_CFG_BYTES ((CM_WBC_IN_HDR_LEN + 7u) & ~7u)

typedef struct {
    uint32_t magic, len;
    int64_t nonce;
    int64_t heartbeat_timeout_us;
    uint32_t cmd_flags;
    uint32_t have_key;
    uint32_t tick_len, reply_len; /**< sizeof cm_pil_tick_t, cm_pil_reply_t of the bridge */
    uint8_t key[CMD_AUTH_KEY_LEN];
    uint8_t wbc_cfg[CM_PIL_CFG_BYTES]; /**< cm_wbc_pack_in_hdr: the whole wbc_config_t */
} cm_pil_cfg_t;

typedef struct {
    int64_t t_us; /**< receive time (board clock) */
    uint32_t bus;
    uint32_t pad;
    cb_can_frame_t f;
} cm_pil_frame_t;

typedef struct {
    uint32_t source; /**< CM_PIL_SRC_* */
    uint32_t pad;
    cb_command_t c;
} cm_pil_cmd_t;

typedef struct {
    uint32_t magic, len;
    uint32_t tick; /**< the WBC's tick counter (0, 1, ...) */
    uint32_t flags;
    int64_t now_us;
    int64_t lockstep_tick;
    cb_board_wbc_sensors_t sens;
    uint32_t n_frames, n_cmds;
    cm_pil_cmd_t cmd[CM_PIL_MAX_CMDS];
    cm_pil_frame_t frame[CM_PIL_MAX_FRAMES];
} cm_pil_tick_t;

typedef struct {
    int32_t kind; /**< CM_PIL_RES_* */
    int32_t verdict;
    int32_t cmd_seq;
    int32_t pad;
    cmd_result_t r;
} cm_pil_result_t;

/** cb_board_wbc_fault_t with its strings copied. */
typedef struct {
    int64_t t_us;
    int64_t i[2];
    double d[3];
    int32_t seq, kind, target, reaction, mode, latency_us, detail, msg;
    char target_name[32];
    char s0[64], s1[64];
    char text[96];
} cm_pil_fault_t;

typedef struct {
    uint32_t magic, len;
    uint32_t tick;
    uint32_t cost_insn; /**< sense + commands + prepare + control + actuate, instructions */
    uint32_t cost_step; /**< wbc_board_control alone */
    uint32_t overruns;  /**< SysTick periods missed before this tick (image clock) */
    int32_t mode;       /**< cmd_sm mode after the tick */
    int32_t n_accepted, n_rejected;
    int32_t have_seq, last_seq;
    uint32_t nan_can;
    uint32_t faults_lost; /**< reports that did not fit this reply */
    uint32_t n_tx, n_results, n_faults;
    uint32_t rx_rejected[CB_CAN_N_BUSES];
    uint32_t pad;
    cmd_auth_stats_t auth_st;
    wbc_input_t in;   /**< what wbc_step received (same layout on both: cm_wbc_replay.h) */
    wbc_output_t out; /**< what it returned */
    wbc_board_joint_t joint[CB_N_JOINTS];
    cm_pil_frame_t tx[CM_PIL_MAX_TX];
    cm_pil_result_t result[CM_PIL_MAX_CMDS];
    cm_pil_fault_t fault[CM_PIL_MAX_FAULTS];
} cm_pil_reply_t;

/* The layouts both sides must agree on (x86-64 / ARM EABI, -fno-short-enums). */
_Static_assert(sizeof(cb_can_frame_t) == 72, "cb_can_frame_t layout");
_Static_assert(sizeof(cb_command_t) == 720 && offsetof(cb_command_t, sig) == 688,
               "cb_command_t layout");
_Static_assert(sizeof(cmd_result_t) == 140, "cmd_result_t layout");
_Static_assert(sizeof(cb_board_wbc_sensors_t) == 152, "sensor sample layout");
_Static_assert(sizeof(wbc_board_joint_t) == 48, "wbc_board_joint_t layout");
_Static_assert(sizeof(cm_pil_cfg_t) == 2120 && sizeof(cm_pil_tick_t) == 23200 &&
                   sizeof(cm_pil_reply_t) == 26208,
               "message sizes (both targets)");
_Static_assert(sizeof(cm_pil_cfg_t) % 8 == 0 && sizeof(cm_pil_tick_t) % 8 == 0 &&
                   sizeof(cm_pil_reply_t) % 8 == 0,
               "messages: 8-byte multiples");

#endif /* WBC_PIL_H */
