"""The stop and flood holes closed (issue 21 section 4), end to end on a running WBC: a
python-lcm client (signing with Python's hmac, independent of the firmware's C) on a private
LCM hub (tcpq://127.0.0.1, loopback) drives the interactive scenario (real time, the operator
heartbeat required: operator.heartbeat_timeout_s = 0.5) and

  * sends unsigned plain stops: each is a protective stop, the WBC stays in BALANCE, a signed
    command without arm_key is refused (CMD_REJ_PSTOP), one signed re-arm restores control;
  * stops its heartbeat for 1 s: a protective stop (cause 2, heartbeat lost), re-armed;
  * floods CB_CMD with forged commands (bounded: 3000) with a signed command every 300: each
    signed one is applied, or refused as shed with an ack saying so and applied on a resend;
  * wraps `seq` (RFC 1982 serial arithmetic, cmd_seq_newer): signed commands from INT32_MAX - 3
    across INT32_MAX into negative numbers are applied, and a replay of a pre-wrap seq after
    the wrap is refused;
  * and the robot stays up the whole run, judged on the emulator's truth.bin.
The session runs until the script is done and then ends it with Ctrl-C, as an operator does
(`make hil run SCENARIO=interactive`): on a loaded machine the run is slower than real time
(RTF 0.44 at load 12), and a fixed simulated length ended it before the script did.
Bounded in count and time; nothing but loopback."""
import hashlib
import hmac
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
from cbtools.lcm import cbhub
from cbtools.hil import live

MODE_BALANCE = 4
REJ_PSTOP, REJ_SHED = 14, 15  # cmd_reason_t (firmware/command/cmd_sm.h)
ARM_KEY = 0x4342474F
N_FORGED, EVERY = 3000, 300


def sign(m, key, nonce):
    m.nonce = nonce
    m.sig = bytes(32)
    m.sig = hmac.new(key, m.encode()[:-32], hashlib.sha256).digest()
    return m


def text(a):
    return bytes(a.text).split(b"\0")[0].decode()


def _session(tmp):
    from cbtools.lcm.lcmtypes import command, command_ack, fault, wbc_state
    key = os.urandom(32)
    kf = tmp / "robot.key"
    fd = os.open(kf, os.O_WRONLY | os.O_CREAT, 0o600)
    os.write(fd, (key.hex() + "\n").encode())
    os.close(fd)
    scen = json.loads(open(os.path.join(ROOT, "hil", "scenarios", "interactive.json")).read())
    scen.update({"operator": {"heartbeat_timeout_s": 0.5}})
    sp = tmp / "interactive_stop_flood.json"
    sp.write_text(json.dumps(scen))
    d = tmp / "run"
    env = dict(os.environ, CB_ROBOT_KEY=str(kf))
    res = {"dir": d, "log": []}
    with cbhub.Hub() as hub:
        proc = subprocess.Popen(
            [sys.executable, os.path.join(ROOT, "tools", "hil", "run.py"), "--scenario", str(sp),
             "--realtime", "--isolated", "--run-dir", str(d), "--quiet",
             "--no-plots", "--lcm-url", hub.url], stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True, env=env)
        try:
            lc = live.connect(hub.url)
            acks = []
            sub_ack = lc.subscribe("CB_CMD_ACK", lambda ch, b: acks.append(command_ack.decode(b)))
            w, deadline = None, time.monotonic() + 120
            while w is None and time.monotonic() < deadline and proc.poll() is None:
                w = live.wait_for(lc, "CB_WBC", wbc_state.decode,
                                  pred=lambda m: m.t_us >= 600_000 and m.mode == MODE_BALANCE,
                                  timeout=1.0)
            assert w is not None, "no CB_WBC in BALANCE from the run"
            # the WBC's time and mode from the acks (the heartbeat's come every 50 ms): no
            # 1 kHz CB_WBC subscription, which a client on a loaded machine cannot keep up with
            clock = {"t_us": w.t_us, "wall": time.monotonic(), "mode": w.mode}

            def on_ack(ch, b):
                a = command_ack.decode(b)
                acks.append(a)
                if a.t_us > clock["t_us"]:
                    clock.update(t_us=a.t_us, wall=time.monotonic(), mode=a.mode_after)

            lc.unsubscribe(sub_ack)
            lc.subscribe("CB_CMD_ACK", on_ack)
            nonce = w.boot_nonce
            seq = [w.cmd_seq + 1000]
            hb = {"on": True, "t": 0.0}
            hb_lost = []  # CB_FAULT protective stops with cause 2 (heartbeat lost)

            def on_fault(ch, b):
                f = fault.decode(b)
                if f.kind == 14 and f.detail == 2:  # KIND_PROTECTIVE_STOP, heartbeat
                    hb_lost.append(f.t_us)
            lc.subscribe("CB_FAULT", on_fault)

            def now_t():
                # sim time runs at most at wall speed (--realtime): extrapolate at most 0.2 s
                return clock["t_us"] + int(min(time.monotonic() - clock["wall"], 0.2) * 1e6)

            def cmd(mode=0, mask=0, arm=0, signed=True, forge=False):
                m = command()
                seq[0] = (seq[0] + 1 + 2**31) % 2**32 - 2**31  # int32, wraps (RFC 1982)
                m.t_us, m.seq, m.mode, m.set_mask, m.arm_key = now_t(), seq[0], mode, \
                    mask, arm
                m.kp_com_N_m, m.kd_com_N_s_m = [400.0, 400.0, 5000.0], [300.0, 300.0, 500.0]
                m.kp_rot_Nm_rad, m.kd_rot_Nm_s_rad = [500.0] * 3, [50.0] * 3
                m.task_link = [-1] * 4
                if signed:
                    sign(m, key, nonce)
                if forge:
                    m.nonce = nonce
                    m.sig = os.urandom(32)
                return m

            def pump(seconds):
                """LCM for `seconds`, with the heartbeat (signed KEEP, nothing set) at 20 Hz."""
                t_end = time.monotonic() + seconds
                while True:
                    if hb["on"] and time.monotonic() - hb["t"] >= 0.05:
                        lc.publish("CB_CMD", cmd().encode())
                        hb["t"] = time.monotonic()
                    live.handle_for(lc, 0.01)
                    if time.monotonic() >= t_end:
                        return

            def send(make, tries=6):
                """Publish make() (fresh seq and time each try) until an ack that is not a
                shed or spuriously stale one (the hub may deliver late on a loaded machine: a
                stale refusal's ack carries the WBC's time, which the next try uses); the list
                of all its acks."""
                got = []
                for _ in range(tries):
                    m = make()
                    lc.publish("CB_CMD", m.encode())
                    a, t_end = None, time.monotonic() + 5.0  # late, not lost, at load 20+
                    while a is None and time.monotonic() < t_end:
                        a = next((x for x in acks if x.seq == m.seq), None)
                        if a is None:
                            pump(0.02)
                    if a is None:
                        continue
                    acks.remove(a)
                    got.append(a)
                    if a.reason != REJ_SHED and "stale" not in text(a):
                        break
                return got

            gains = lambda arm=0: (lambda: cmd(0, 2, arm))  # noqa: E731  SET_GAINS
            pump(1.0)  # heartbeats: their acks (stale or not) carry the WBC's time
            res["rearm0"] = send(lambda: cmd(0, 0, ARM_KEY))
            pump(0.2)
            # 1. unsigned plain stops (anyone): protective, held up
            stops = []
            for i in range(50):
                m = cmd(5, 0, signed=False)
                m.seq = 7 + i
                lc.publish("CB_CMD", m.encode())
                pump(0.005)
            pump(0.3)
            stops = [a for a in acks if 7 <= a.seq < 57 and "protective stop" in text(a)]
            res["stop_acks"] = stops
            res["mode_after_stops"] = clock["mode"]
            res["refused_in_pstop"] = send(gains())  # without arm_key: refused while held
            res["rearm1"] = send(gains(ARM_KEY))
            pump(0.3)
            # 2. heartbeat lost: none until the WBC reports the stop (its time runs slower
            # than the wall clock on a loaded machine), at most 20 s
            hb["on"], n0, t_end = False, len(hb_lost), time.monotonic() + 20.0
            while len(hb_lost) == n0 and time.monotonic() < t_end:
                pump(0.05)
            res["hb_lost_seen"] = len(hb_lost) > n0
            hb["on"] = True
            res["mode_after_hb_loss"] = clock["mode"]
            for _ in range(3):
                lc.publish("CB_CMD", cmd(0, 2).encode())
                pump(0.05)
            res["rearm2"] = send(gains(ARM_KEY))
            pump(0.2)
            # 3. a flood of forged commands, a signed one every EVERY
            flood, t0 = [], time.monotonic()
            for i in range(N_FORGED):
                lc.publish("CB_CMD", cmd(0, 2, signed=False, forge=True).encode())
                if i % EVERY == EVERY - 1:  # with arm_key: also re-arms after a lag-induced
                    flood.append(send(gains(ARM_KEY)))  # heartbeat loss on a loaded machine
            res["flood"], res["flood_s"] = flood, time.monotonic() - t0
            pump(0.2)
            # 4. seq wraps: INT32_MAX - 3 ... INT32_MAX, INT32_MIN, ... (a jump of < 2^31 is newer)
            seq[0] = 2**31 - 5
            res["wrap"] = [send(gains(ARM_KEY)) for _ in range(8)]
            pump(0.1)

            def replay():  # a pre-wrap seq, freshly stamped and signed: not newer. One that
                # was never sent (the wrap phase began at 2^31 - 4), so that no earlier ack
                # (a heartbeat's: they take seqs too) carries it
                m = cmd(0, 2, ARM_KEY, signed=False)
                m.seq = 2**31 - 50
                return sign(m, key, nonce)
            res["replay"] = send(replay, tries=1)
            pump(0.2)
            res["after_flood"] = send(gains(ARM_KEY))
            pump(1.0)  # the hub may deliver late: collect the acks still under way
            res["all_acks"] = list(acks)
            res["mode_end"] = clock["mode"]
            proc.send_signal(signal.SIGINT)  # end the interactive session (summary follows)
            out, _ = proc.communicate(timeout=300)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    res["rc"], res["out"] = proc.returncode, out
    return res


def test_stops_flood_operator_keeps_control_robot_up(tmp_path):
    """Order-independent where the hub's delivery (seconds late on a loaded machine) can
    reorder what this client sees: the WBC's own reports say what happened in its time."""
    r = _session(tmp_path)
    ok = lambda g: bool(g) and g[-1].accepted  # noqa: E731
    assert ok(r["rearm0"]), [text(a) for a in r["rearm0"]]
    # unsigned stops: acknowledged as protective stops, the WBC still balancing
    assert len(r["stop_acks"]) >= 1 and all(a.accepted for a in r["stop_acks"])
    assert all(a.mode_after == MODE_BALANCE for a in r["stop_acks"])
    # in a protective stop a signed command without arm_key was refused whole
    acks = r["all_acks"]
    assert any(a.reason == REJ_PSTOP and not a.accepted for a in acks), \
        sorted({text(a) for a in acks})
    assert ok(r["rearm1"]) and ok(r["rearm2"])
    assert r["hb_lost_seen"], "no CB_FAULT protective stop (heartbeat lost) within 20 s"
    # the flood: every signed command applied (a shed one told so, then applied on a resend)
    assert len(r["flood"]) == N_FORGED // EVERY
    for g in r["flood"]:
        assert ok(g), [text(a) for a in g]
        assert all(a.accepted or a.reason in (REJ_SHED, REJ_PSTOP) or "stale" in text(a)
                   for a in g), [text(a) for a in g]
    # the wrap: every signed command across INT32_MAX applied, on both sides of it
    for g in r["wrap"]:
        assert ok(g), [(a.seq, text(a)) for a in g]
    wrapped = [a.seq for g in r["wrap"] for a in g if a.accepted]
    assert any(s >= 2**31 - 4 for s in wrapped) and any(s < 0 for s in wrapped), wrapped
    # ... and a pre-wrap seq replayed after it is refused whole
    assert r["replay"] and not r["replay"][-1].accepted, [text(a) for a in r["replay"]]
    assert "replay" in text(r["replay"][-1]) or "seq" in text(r["replay"][-1]), \
        text(r["replay"][-1])
    assert ok(r["after_flood"]), [text(a) for a in r["after_flood"]]
    assert r["mode_end"] == MODE_BALANCE
    # the WBC's own account: protective stops reported with their cause, and re-armed
    d = r["dir"]
    assert r["rc"] == 0 and (d / "summary.json").exists(), r["out"][-3000:]
    rep = [json.loads(x) for x in (d / "faults_wbc.jsonl").read_text().splitlines()]
    ps = [x for x in rep if x["kind"] == "protective_stop"]
    assert any(x["reaction"] == "hold" and x["detail"] == 1 for x in ps), ps
    assert any(x["reaction"] == "hold" and x["detail"] == 2 for x in ps), ps
    assert sum(x["reaction"] == "rearmed" for x in ps) >= 2, ps
    assert all(x["mode"] == "BALANCE" for x in ps), ps
    c = json.loads((d / "summary.json").read_text())["wbc_timing"]["commands"]
    assert c["CMD_AUTH_BAD_SIG"] >= 1, c
    # the robot stayed up, on the emulator's truth
    meta = json.loads((d / "truth.json").read_text())
    t = np.fromfile(d / "truth.bin").reshape(-1, meta["n_cols"])
    cols, i = {}, 0
    for name, k in meta["columns"]:
        cols[name] = slice(i, i + k)
        i += k
    assert t[-1, cols["t_s"]][0] >= 19.9  # the whole run (truth every record_divisor steps)
    assert not (t[:, cols["fallen"]] > 0).any(), "the emulator's fall detector fired"
    # the log stays bounded: the accepted-command lines are rate limited
    n_lines = (d / "cb_wbc_fw.log").read_text().count(" command seq ")
    assert n_lines < 400, n_lines
