/* The explanation of a WBC board report as text (wbc_board.h), for hosted ports: snprintf,
 * so not linked into the bare-metal image (no stdio there; it logs the numbers). */
#include <stdio.h>

#include "wbc_board/wbc_board.h"

void wbc_board_fault_text(const cb_board_wbc_fault_t *f, char *buf, int len)
{
    const size_t n = (size_t)len;
    switch (f->msg) {
    case CB_WBC_MSG_SILENT:
        snprintf(buf, n, "no state frame for %lld us%s", (long long)f->i[0],
                 f->i[1] ? "; leg/torso: held as a locked joint" : "");
        break;
    case CB_WBC_MSG_LATCHED:
        snprintf(buf, n, "board reports latched faults 0x%03x%s", (unsigned)f->i[0],
                 f->i[1] ? " (command timeout: clearing)" : "");
        break;
    case CB_WBC_MSG_RECOVERED: snprintf(buf, n, "state frames again, no latched fault"); break;
    case CB_WBC_MSG_LEG_FAULTED:
        snprintf(buf, n, "leg/torso board faulted: controlled descent");
        break;
    case CB_WBC_MSG_LEG_LOST: snprintf(buf, n, "leg/torso board lost: controlled descent"); break;
    case CB_WBC_MSG_TOO_MANY:
        snprintf(buf, n, "%d boards lost (> %d): controlled descent", (int)f->i[0], (int)f->i[1]);
        break;
    case CB_WBC_MSG_SUPPLY_LOW:
        snprintf(buf, n, "supply %.1f MPa (filtered) < %.0f MPa: torque limits x %.2f", f->d[0],
                 f->d[1], f->d[2]);
        break;
    case CB_WBC_MSG_SUPPLY_OK: snprintf(buf, n, "supply pressure back: full torque limits"); break;
    case CB_WBC_MSG_ASSERT:
        snprintf(buf, n, "CB_ASSERT %s:%d %s", f->s[0], (int)f->i[0], f->s[1]);
        break;
    case CB_WBC_MSG_STEP_FAILED:
        snprintf(buf, n, "wbc_step failed %d ticks in a row (%s): controlled descent", (int)f->i[0],
                 f->s[0]);
        break;
    case CB_WBC_MSG_NAN_CAN:
        snprintf(buf, n, "non-finite command replaced by board damping");
        break;
    case CB_WBC_MSG_PSTOP:
        if (f->i[0] == 2) {
            snprintf(buf, n, "operator heartbeat lost (%lld ms): protective stop, held up",
                     (long long)f->i[1]);
        } else {
            snprintf(buf, n, "unauthenticated stop: protective stop, held up; re-arm signed");
        }
        break;
    case CB_WBC_MSG_REARMED:
        snprintf(buf, n, "signed re-arm: protective stop cleared after %lld ms",
                 (long long)f->i[0]);
        break;
    case CB_WBC_MSG_IMU:
        snprintf(buf, n, "IMU %s (residual %.3f %.3f %.3f rad/s)%s",
                 f->i[0] == 1   ? "NaN"
                 : f->i[0] == 2 ? "frozen"
                                : "disagrees with the legs",
                 f->d[0], f->d[1], f->d[2],
                 f->i[1] ? ": attitude from the leg kinematics" : ": no double stance");
        break;
    case CB_WBC_MSG_TEXT:
    default: snprintf(buf, n, "%s", f->text != NULL ? f->text : ""); break;
    }
}
