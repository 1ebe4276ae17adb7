#!/usr/bin/env python3
"""Command the WBC of a running HIL (CB_CMD over LCM; validated whole by the firmware,
docs/lcm.md) and print its CB_CMD_ACK.

    tools/hil/cmd.py mode BALANCE          (IDLE, GCOMP_HUNG, GCOMP, BALANCE, FAULT)
    tools/hil/cmd.py com X Y Z             CoM target, world frame, m (BALANCE)
    tools/hil/cmd.py gains KP_XY KD_XY KP_Z KD_Z     CoM gains of (29): N/m, N s/m
    make cmd ARGS="com 0.02 0 0.78"

Every command but `mode FAULT` (the e-stop, accepted from anyone) is signed with the robot key
(HMAC-SHA256, tools/hil/cbauth.py; --key, else $CB_ROBOT_KEY, else
${XDG_CONFIG_HOME:-~/.config}/cb-balance/robot.key from `make key`), for the WBC's boot nonce
and with a seq newer than its last authenticated one, both read from CB_WBC first.
The unsigned `mode FAULT` is the keyless stop, a protective stop that keeps the robot
balancing (issue 21, docs/faults.md "Stop policy"); every signed command sent from here
carries arm_key, so the next one (e.g. `mode BALANCE`, `gains ...`) re-arms.

The same ranges as the firmware are checked here first, so a typo is refused before anything
is sent; the firmware then checks everything again (support hull, transitions, arming) and
either applies the whole command or nothing. Exit 0 accepted, 1 rejected / no answer,
2 bad arguments / no run.
"""
import argparse
import math
import os
import select
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
from cbtools.hil import cbauth
from cbtools.hil import live

# cmd_reason_t CMD_REJ_AUTH, cmd_field_t CMD_F_T_US / CMD_F_SEQ (firmware/command/cmd_sm.h)
REJ_AUTH, F_T_US, F_SEQ = 13, 0, 1
# sends of one command refused for its time or seq (each re-read and re-signed; see the loop)
STALE_TRIES = 4
MODES = {"IDLE": 1, "GCOMP_HUNG": 2, "GCOMP": 3, "BALANCE": 4, "FAULT": 5}
# docs/lcm.md "Commands", cmd_limits_default
LIMITS = {"com_xy": 0.5, "com_z": (0.40, 1.00), "kp": (0.0, 20000.0), "kd": (0.0, 2000.0)}


def num(text, what):
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{what}: must be finite, got {text!r}")
    return v


def build(a):
    """(mode, set_mask, com[3], kp[3], kd[3]) from the arguments, all checked."""
    from cbtools.lcm.lcmtypes import command as C
    com, kp, kd = [0.0] * 3, [0.0] * 3, [0.0] * 3
    if a.what == "mode":
        if len(a.args) != 1 or a.args[0].upper() not in MODES:
            raise ValueError(f"mode: one of {', '.join(MODES)}")
        return MODES[a.args[0].upper()], 0, com, kp, kd
    if a.what == "com":
        if len(a.args) != 3:
            raise ValueError("com: three numbers X Y Z (world frame, m)")
        com = [num(x, f"com {'xyz'[i]}") for i, x in enumerate(a.args)]
        if max(abs(com[0]), abs(com[1])) > LIMITS["com_xy"]:
            raise ValueError(f"com: |x|, |y| must be <= {LIMITS['com_xy']} m")
        lo, hi = LIMITS["com_z"]
        if not lo <= com[2] <= hi:
            raise ValueError(f"com: z must be within [{lo}, {hi}] m")
        return C.MODE_KEEP, C.SET_COM, com, kp, kd
    if a.what == "gains":
        if len(a.args) != 4:
            raise ValueError("gains: four numbers KP_XY KD_XY KP_Z KD_Z (N/m, N s/m, N/m, N s/m)")
        kp_xy, kd_xy, kp_z, kd_z = (num(x, n) for x, n in
                                    zip(a.args, ("KP_XY", "KD_XY", "KP_Z", "KD_Z")))
        for v, n, (lo, hi) in ((kp_xy, "KP_XY", LIMITS["kp"]), (kp_z, "KP_Z", LIMITS["kp"]),
                               (kd_xy, "KD_XY", LIMITS["kd"]), (kd_z, "KD_Z", LIMITS["kd"])):
            if not lo <= v <= hi:
                raise ValueError(f"gains: {n} = {v:g} outside [{lo:g}, {hi:g}]")
        return C.MODE_KEEP, C.SET_GAINS, com, [kp_xy, kp_xy, kp_z], [kd_xy, kd_xy, kd_z]
    raise ValueError(f"unknown command {a.what!r}: mode, com or gains")


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("what", help="mode | com | gains")
    ap.add_argument("args", nargs="*")
    ap.add_argument("--url", default=None)
    ap.add_argument("--timeout", type=float, default=3.0)
    ap.add_argument("--key", default=None, help="robot key file (default $CB_ROBOT_KEY or "
                    "~/.config/cb-balance/robot.key)")
    a = ap.parse_args(argv)
    try:
        mode, mask, com, kp, kd = build(a)
    except ValueError as e:
        print(f"cmd: {e}", file=sys.stderr)
        return 2
    from cbtools.lcm.lcmtypes import command, command_ack, wbc_state
    try:
        lc = live.connect(a.url)
    except live.LiveError as e:
        print(f"cmd: {e}", file=sys.stderr)
        return 2
    plain_stop = mode == MODES["FAULT"] and mask == 0
    key = None
    if not plain_stop:  # an e-stop needs no key; everything else does
        try:
            key = cbauth.load_key(a.key)
        except cbauth.KeyError_ as e:
            print(f"cmd: {e}", file=sys.stderr)
            return 2
    w = live.wait_for(lc, "CB_WBC", wbc_state.decode, timeout=max(3.0, a.timeout))
    if w is None:
        print(f"cmd: no CB_WBC on {live.url_of(a.url)} within {max(3.0, a.timeout):g} s: no WBC running there",
              file=sys.stderr)
        return 2

    def newest_wbc(first):
        """Drain what the hub has queued (it may deliver late on a loaded machine) and return
        the newest CB_WBC: its time, boot nonce and last authenticated seq."""
        seen = [first]
        sub_w = lc.subscribe("CB_WBC", lambda ch, d: seen.append(wbc_state.decode(d)))
        t_end = time.monotonic() + 0.5
        while time.monotonic() < t_end:
            r, _, _ = select.select([lc.fileno()], [], [], 0.002)
            if not r:
                break
            lc.handle()
        lc.unsubscribe(sub_w)
        return max(seen, key=lambda x: x.t_us)

    got = []
    sub = lc.subscribe("CB_CMD_ACK", lambda ch, d: got.append(command_ack.decode(d)))
    ack = None
    refused = []  # (local time sent, WBC time in its ack) of each command refused for its time
    for attempt in range(STALE_TRIES):
        w = newest_wbc(w)
        m = command()
        # the firmware refuses t_us more than 500 ms away from its time. The newest CB_WBC's is
        # the first guess. After a refusal the ack holds the WBC's time when it refused, about
        # when the refused command reached it; the hub may deliver that ack late (at load 20-35
        # on 2 cores CB_WBC and acks came seconds late, tests/hil/test_live_push.py), so the
        # WBC's time now is that plus what has passed here since, at the run's real-time
        # factor: 1 until two refusals measure it (a live run is paced to real time but falls
        # behind it on a starved machine; a lockstep run goes faster).
        m.t_us = w.t_us
        if refused:
            (s0, w0), (s1, w1) = refused[0], refused[-1]
            rtf = min(max((w1 - w0) * 1e-6 / (s1 - s0), 0.02), 5.0) if s1 > s0 else 1.0
            m.t_us = int(w1 + (time.monotonic() - s1) * rtf * 1e6)
        # newer than the last authenticated seq, and ahead of the scripted operator's next
        # ones (it streams every 10 ms and numbers its commands after the WBC's cmd_seq)
        # seq is a 32-bit serial number (RFC 1982, firmware/command/cmd_sm.h): it wraps
        m.seq = (int(w.cmd_seq) + 1000 + attempt + 2**31) % 2**32 - 2**31
        m.arm_key = command.ARM_KEY
        m.mode = mode
        m.set_mask = mask
        m.com_target_w = com
        m.kp_com_N_m, m.kd_com_N_s_m = kp, kd
        m.task_link = [-1] * 4
        m.sig = bytes(32)  # unsigned (python-lcm would send b"" as 0 bytes)
        if key is not None:
            cbauth.sign(m, key, w.boot_nonce)
        lc.publish("CB_CMD", m.encode())
        t_sent = time.monotonic()
        deadline = time.time() + a.timeout
        while time.time() < deadline and not any(x.seq == m.seq for x in got):
            live.handle_for(lc, 0.05)
        ack = next((x for x in got if x.seq == m.seq), None)
        # a command overtaken by time or by another sender's seq: read CB_WBC again, re-sign
        if ack is None or ack.accepted or not (ack.reason == REJ_AUTH and
                                               ack.field in (F_T_US, F_SEQ)):
            break
        why = bytes(ack.text).split(b"\0")[0].decode(errors="replace")
        print(f"cmd: seq {m.seq} refused ({why}; t_us {m.t_us}, WBC at {ack.t_us}): "
              f"re-reading the WBC's time and sending again", file=sys.stderr)
        if ack.field == F_T_US:
            refused.append((t_sent, ack.t_us))
    lc.unsubscribe(sub)
    if ack is None:
        print(f"cmd: no CB_CMD_ACK for seq {m.seq} within {a.timeout:g} s", file=sys.stderr)
        return 1
    text = bytes(ack.text).split(b"\0")[0].decode(errors="replace")
    names = {v: k for k, v in MODES.items()}
    print(f"cmd: {'ACCEPTED' if ack.accepted else 'REJECTED'} (mode "
          f"{names.get(ack.mode_before, ack.mode_before)} -> "
          f"{names.get(ack.mode_after, ack.mode_after)}): {text}")
    return 0 if ack.accepted else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
