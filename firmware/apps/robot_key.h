/**
 * @file robot_key.h
 * @brief Host port of command authentication (cmd_auth.h): the robot key file and the boot
 *        nonce. File I/O and the OS entropy source live here, never in firmware/command.
 *
 * Key file: ${CB_ROBOT_KEY} if set, else ${XDG_CONFIG_HOME:-$HOME/.config}/cb-balance/robot.key,
 * created by `make key` (tools/hil/cbauth.py), or per run by tools/hil/run.py. Content: 64 hex
 * digits (32 random bytes), optional trailing newline. It must be a regular file that only its
 * owner may read (mode 0600 or 0400): a key readable by others is refused, like ssh does. The
 * key is never printed, logged or published; error messages name the path only.
 */
#ifndef ROBOT_KEY_H
#define ROBOT_KEY_H

#include <stdint.h>

#include "cb_status.h"
#include "command/cmd_auth.h"

/** Path the key is read from ($CB_ROBOT_KEY or the default); "" if no HOME either. */
const char *robot_key_path(char *buf, int len);

/** Read the key. CB_ERR_IO (missing, unreadable), CB_ERR_RANGE (not 64 hex digits),
 *  CB_ERR_STATE (group/other may read it, or another user owns it), with a message in err
 *  (never the key). Opened O_NOFOLLOW | O_NONBLOCK: a symlink is refused, a FIFO does not
 *  block the start (refused as not a regular file). */
cb_status_t robot_key_load(const char *path, uint8_t key[CMD_AUTH_KEY_LEN], char *err, int err_len);

/** A random 64-bit boot nonce from getrandom() (non-zero). CB_ERR_IO if the OS has none. */
cb_status_t robot_nonce_draw(int64_t *nonce);

#endif /* ROBOT_KEY_H */
