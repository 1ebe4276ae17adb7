/**
 * @file tlm_channels.h
 * @brief LCM channel names and URLs of the CB system (docs/lcm.md). tools/lcm/cblog.py holds
 *        the same list for Python; tests/lcm checks that they agree.
 */
#ifndef TLM_CHANNELS_H
#define TLM_CHANNELS_H

#define TLM_CH_STATE "CB_STATE"     /**< cblcm.robot_state, WBC -> operator */
#define TLM_CH_WBC "CB_WBC"         /**< cblcm.wbc_state, WBC internals */
#define TLM_CH_JOINTS "CB_JOINTS"   /**< cblcm.joint_status, 34 joint boards */
#define TLM_CH_TRUTH "CB_TRUTH"     /**< cblcm.truth, emulator ground truth */
#define TLM_CH_CMD "CB_CMD"         /**< cblcm.command, operator -> WBC */
#define TLM_CH_CMD_ACK "CB_CMD_ACK" /**< cblcm.command_ack, WBC -> operator */
#define TLM_CH_PUSH "CB_PUSH"       /**< cblcm.push, operator/scenario -> emulator */
#define TLM_CH_FAULT "CB_FAULT"     /**< cblcm.fault, detected faults and reactions (issue 11) */

/** Default LCM URL (loopback TCP hub); the environment variable LCM_DEFAULT_URL overrides. */
#define TLM_DEFAULT_URL "tcpq://127.0.0.1:7700"

#endif /* TLM_CHANNELS_H */
