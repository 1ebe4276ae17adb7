"""Who may command the robot (issue 11), end to end: a python-lcm client (not the project's
CLI) sends CB_CMD messages to the WBC of a running HIL (the interactive scenario, 12 s, real
time) and reads its CB_CMD_ACK: unsigned, forged, wrong-key, replayed, old-nonce and stale
commands are refused whole with their reason, a correctly signed one is applied, and an
unsigned plain stop is accepted from anyone, as a protective stop that keeps the robot up
(issue 21; tests/hil/test_stop_flood_live.py covers the re-arm, heartbeat and flood). The robot key never shows in the LCM log, the
logs or summary.json. The signature is computed here with Python's hmac over python-lcm's
encoding: independent of the firmware's own C code."""
import hashlib
import hmac
import json
import os
import subprocess
import sys
import time

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
from cbtools.lcm import cbhub
from cbtools.hil import live

REJ_AUTH = 13  # cmd_reason_t CMD_REJ_AUTH (firmware/command/cmd_sm.h)
# the ack names the verdict in its text (cmd_auth.c verdict_text)
VERDICT_TEXT = {"CMD_AUTH_UNSIGNED": "unsigned", "CMD_AUTH_NO_KEY": "no robot key",
                "CMD_AUTH_BAD_SIG": "bad signature", "CMD_AUTH_NONCE": "another boot",
                "CMD_AUTH_REPLAY": "replayed", "CMD_AUTH_STALE": "stale t_us"}
MODE_BALANCE, MODE_FAULT = 4, 5


def sign(m, key, nonce):
    m.nonce = nonce
    m.sig = bytes(32)
    m.sig = hmac.new(key, m.encode()[:-32], hashlib.sha256).digest()
    return m


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    from cbtools.lcm.lcmtypes import command, command_ack, wbc_state
    tmp = tmp_path_factory.mktemp("auth")
    key = os.urandom(32)
    kf = tmp / "robot.key"
    fd = os.open(kf, os.O_WRONLY | os.O_CREAT, 0o600)
    os.write(fd, (key.hex() + "\n").encode())
    os.close(fd)
    scen = json.loads(open(os.path.join(ROOT, "hil", "scenarios", "interactive.json")).read())
    scen.update({"short_duration_s": 12.0})  # real time: room for a slow client and hub
    sp = tmp / "interactive_auth.json"
    sp.write_text(json.dumps(scen))
    d = tmp / "run"
    env = dict(os.environ, CB_ROBOT_KEY=str(kf))
    acks, sent, seen = {}, [], []
    with cbhub.Hub() as hub:
        proc = subprocess.Popen(
            [sys.executable, os.path.join(ROOT, "tools", "hil", "run.py"), "--scenario", str(sp),
             "--short", "--realtime", "--run-dir", str(d), "--quiet", "--no-plots",
             "--lcm-url", hub.url], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env=env)
        try:
            lc = live.connect(hub.url)
            got = []
            lc.subscribe("CB_CMD_ACK", lambda ch, b: got.append(command_ack.decode(b)))
            w = None
            deadline = time.monotonic() + 900  # may wait for other HIL runs (one at a time)
            while w is None and time.monotonic() < deadline and proc.poll() is None:
                w = live.wait_for(lc, "CB_WBC", wbc_state.decode,
                                  pred=lambda m: m.t_us >= 1_000_000 and m.mode == MODE_BALANCE,
                                  timeout=1.0)
            assert w is not None, "no CB_WBC in BALANCE from the run"
            # keep only the newest CB_WBC, undecoded (1 kHz: decoding each one would make this
            # client fall behind on a loaded machine)
            last = [w.encode()]
            sub = lc.subscribe("CB_WBC", lambda ch, b: last.__setitem__(0, b))
            nonces = set()

            def fresh():
                live.handle_for(lc, 0.01)
                x = wbc_state.decode(last[0])
                nonces.add(x.boot_nonce)
                return x

            def send(name, make):
                """Publish make(attempt) and wait for its ack. On a loaded machine the WBC's
                telemetry ring may drop an ack (it shares the ring with the 1 kHz state; the
                WBC's exit line counts the drops), and this client may see CB_WBC late, so
                that its stamp is stale: then a fresh message (new seq, new time) is sent, up
                to 4 times. Every attempt is counted for the counter checks."""
                for attempt in range(4):
                    m = make(attempt)
                    sent.append(name)
                    lc.publish("CB_CMD", m.encode())
                    # wall-clock, from what was measured: at load 20+ on the 2-core machine the
                    # hub delivered acks up to 8 s late (1.5 s failed 6 cases in make test-fresh)
                    a, t_end = None, time.monotonic() + 10.0
                    while a is None and time.monotonic() < t_end:
                        a = next((x for x in got if x.seq == m.seq), None)
                        if a is None:
                            live.handle_for(lc, 0.02)
                    if a is not None:
                        got.remove(a)
                        seen.append(a)
                        spurious_stale = (name != "stale" and a.reason == REJ_AUTH
                                          and "stale t_us" in text(a))
                        if not spurious_stale:
                            acks[name] = a
                            return m
                        hint[:] = [a.t_us, time.monotonic()]  # the WBC's time, as cmd.py does
                acks[name] = None
                return m

            hint = []  # (WBC time in an ack, when it arrived): after a stale refusal

            def gains(seq):
                x = fresh()
                m = command()
                t = x.t_us  # real time run: sim time advances with the wall clock
                if hint:
                    t = max(t, hint[0] + int((time.monotonic() - hint[1]) * 1e6))
                m.t_us, m.seq, m.mode, m.set_mask = t, seq, command.MODE_KEEP, \
                    command.SET_GAINS
                m.kp_com_N_m, m.kd_com_N_s_m = [400.0, 400.0, 5000.0], [300.0, 300.0, 500.0]
                m.kp_rot_Nm_rad, m.kd_rot_Nm_s_rad = [500.0] * 3, [50.0] * 3
                m.task_link = [-1] * 4
                return m, x

            seq = [fresh().cmd_seq + 1000]

            def nxt():
                seq[0] += 1
                return seq[0]

            def unsigned(_):
                return gains(nxt())[0]

            def forged(_):
                m, x = gains(nxt())
                sign(m, key, x.boot_nonce)
                m.sig = bytes([m.sig[0] ^ 0x01]) + m.sig[1:]
                return m

            def wrong_key(_):
                m, x = gains(nxt())
                return sign(m, bytes(b ^ 0x5A for b in key), x.boot_nonce)

            def old_nonce(_):
                m, x = gains(nxt())
                return sign(m, key, x.boot_nonce ^ 0x1)

            def stale(_):
                m, x = gains(nxt())
                m.t_us -= 1_000_000
                return sign(m, key, x.boot_nonce)

            def good(_):
                m, x = gains(nxt())
                return sign(m, key, x.boot_nonce)

            send("unsigned", unsigned)
            send("forged", forged)
            send("wrong_key", wrong_key)
            send("old_nonce", old_nonce)
            send("stale", stale)
            g = send("good", good)
            send("replayed", lambda _: g)  # verbatim, every attempt
            nonce_seen = nonces | {w.boot_nonce}
            cmd_seq_after = fresh().cmd_seq

            def stop(attempt):  # from anyone: no key, no seq, no time
                m = command()
                m.mode, m.seq, m.task_link = command.MODE_FAULT, 7 + attempt, [-1] * 4
                return m
            send("stop", stop)
            lc.unsubscribe(sub)
            out, _ = proc.communicate(timeout=300)
        finally:
            if proc.poll() is None:
                proc.kill()
    return {"dir": d, "rc": proc.returncode, "out": out, "acks": acks, "key": key, "sent": sent,
            "seen": seen,
            "nonces": nonce_seen, "cmd_seq_after": cmd_seq_after, "good_seq": g.seq}


def text(a):
    return bytes(a.text).split(b"\0")[0].decode()


@pytest.mark.parametrize("name,why", [
    ("unsigned", "unsigned"), ("forged", "bad signature"), ("wrong_key", "bad signature"),
    ("old_nonce", "another boot"), ("stale", "stale"), ("replayed", "replayed")])
def test_unauthenticated_commands_are_refused_whole(session, name, why):
    a = session["acks"][name]
    assert a is not None, f"no CB_CMD_ACK for the {name} command"
    assert not a.accepted and a.reason == REJ_AUTH, text(a)
    assert why in text(a), text(a)
    assert a.mode_before == a.mode_after == MODE_BALANCE


def test_signed_command_applied_and_stop_from_anyone(session):
    g, s = session["acks"]["good"], session["acks"]["stop"]
    assert g is not None and g.accepted, text(g) if g else "no ack"
    # CB_WBC publishes the last authenticated seq (a resent good one is newer still)
    assert session["cmd_seq_after"] == session["good_seq"]
    # the keyless stop is a protective stop: still BALANCE, held up (issue 21)
    assert s is not None and s.accepted and s.mode_after == MODE_BALANCE, text(s) if s else "-"
    assert "protective stop" in text(s), text(s)
    assert len(session["nonces"]) == 1 and 0 not in session["nonces"]


def test_rejections_counted_and_key_never_leaked(session):
    # the run completes (its verdict is not this test's)
    d = session["dir"]
    assert (d / "summary.json").exists() and "judged on the emulator's truth" in session["out"], \
        session["out"]
    assert "stopped after 12000 cycles" in (d / "cb_wbc_fw.log").read_text()
    c = json.loads((d / "summary.json").read_text())["wbc_timing"]["commands"]
    # every command sent was judged and counted exactly once (the script's two are OK too)
    assert c["CMD_AUTH_OK"] - 2 + c["CMD_AUTH_ESTOP"] + c["auth_rejected"] == \
        len(session["sent"]), (c, session["sent"])
    assert c["auth_rejected"] == sum(c[v] for v in VERDICT_TEXT)
    # and each refusal an ack reported is in its verdict's counter
    for v, why in VERDICT_TEXT.items():
        n_acks = sum(1 for a in session["seen"] if a.reason == REJ_AUTH and why in text(a))
        assert c[v] >= n_acks >= (0 if v == "CMD_AUTH_NO_KEY" else 1), (v, c)
    assert c["CMD_AUTH_NO_KEY"] == 0 and c["CMD_AUTH_ESTOP"] >= 1 and c["CMD_AUTH_BAD_SIG"] >= 2
    k = session["key"]
    for f in d.iterdir():
        if f.name == "robot.key" or not f.is_file():
            continue
        b = f.read_bytes()
        assert k not in b and k.hex().encode() not in b and k.hex().upper().encode() not in b, f
