"""Who may command the robot (issue 11), end to end: a python-lcm client (not the project's
CLI) sends CB_CMD messages to the WBC of a running HIL (the interactive scenario, 5 s, real
time) and reads its CB_CMD_ACK: unsigned, forged, wrong-key, replayed, old-nonce and stale
commands are refused whole with their reason, a correctly signed one is applied, and an
unsigned plain stop is accepted from anyone. The robot key never shows in the LCM log, the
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
sys.path.insert(0, os.path.join(ROOT, "tools", "lcm"))
sys.path.insert(0, os.path.join(ROOT, "tools", "hil"))
import cbhub  # noqa: E402
import live  # noqa: E402

REJ_AUTH = 13  # cmd_reason_t CMD_REJ_AUTH (firmware/command/cmd_sm.h)
MODE_BALANCE, MODE_FAULT = 4, 5


def sign(m, key, nonce):
    m.nonce = nonce
    m.sig = bytes(32)
    m.sig = hmac.new(key, m.encode()[:-32], hashlib.sha256).digest()
    return m


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    from cblcm import command, command_ack, wbc_state
    tmp = tmp_path_factory.mktemp("auth")
    key = os.urandom(32)
    kf = tmp / "robot.key"
    fd = os.open(kf, os.O_WRONLY | os.O_CREAT, 0o600)
    os.write(fd, (key.hex() + "\n").encode())
    os.close(fd)
    scen = json.loads(open(os.path.join(ROOT, "hil", "scenarios", "interactive.json")).read())
    scen.update({"short_duration_s": 5.0})
    sp = tmp / "interactive_auth.json"
    sp.write_text(json.dumps(scen))
    d = tmp / "run"
    env = dict(os.environ, CB_ROBOT_KEY=str(kf))
    acks = {}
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
            newest = [w]
            sub = lc.subscribe("CB_WBC", lambda ch, b: newest.append(wbc_state.decode(b)))

            def fresh():
                live.handle_for(lc, 0.01)
                return max(newest, key=lambda x: x.t_us)

            def send(name, m):
                lc.publish("CB_CMD", m.encode())
                t_end = time.monotonic() + 3.0
                while time.monotonic() < t_end:
                    a = next((x for x in got if x.seq == m.seq), None)
                    if a is not None:
                        got.remove(a)
                        acks[name] = a
                        return
                    live.handle_for(lc, 0.02)
                acks[name] = None

            def gains(seq):
                x = fresh()
                m = command()
                m.t_us, m.seq, m.mode, m.set_mask = x.t_us, seq, command.MODE_KEEP, \
                    command.SET_GAINS
                m.kp_com_N_m, m.kd_com_N_s_m = [400.0, 400.0, 5000.0], [300.0, 300.0, 500.0]
                m.kp_rot_Nm_rad, m.kd_rot_Nm_s_rad = [500.0] * 3, [50.0] * 3
                m.task_link = [-1] * 4
                return m, x

            base = fresh().cmd_seq + 1000
            m, x = gains(base + 1)
            send("unsigned", m)
            m, x = gains(base + 2)
            sign(m, key, x.boot_nonce)
            m.sig = bytes([m.sig[0] ^ 0x01]) + m.sig[1:]
            send("forged", m)
            m, x = gains(base + 3)
            sign(m, bytes(b ^ 0x5A for b in key), x.boot_nonce)
            send("wrong_key", m)
            m, x = gains(base + 4)
            sign(m, key, x.boot_nonce ^ 0x1)
            send("old_nonce", m)
            m, x = gains(base + 5)
            m.t_us -= 1_000_000
            sign(m, key, x.boot_nonce)
            send("stale", m)
            good, x = gains(base + 6)
            sign(good, key, x.boot_nonce)
            send("good", good)
            send("replayed", good)
            nonce_seen = {w.boot_nonce for w in newest}
            cmd_seq_after = fresh().cmd_seq
            stop = command()  # from anyone: no key, no seq, no time
            stop.mode, stop.seq, stop.task_link = command.MODE_FAULT, 7, [-1] * 4
            send("stop", stop)
            lc.unsubscribe(sub)
            out, _ = proc.communicate(timeout=300)
        finally:
            if proc.poll() is None:
                proc.kill()
    return {"dir": d, "rc": proc.returncode, "out": out, "acks": acks, "key": key,
            "nonces": nonce_seen, "cmd_seq_after": cmd_seq_after, "good_seq": good.seq}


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
    assert session["cmd_seq_after"] == session["good_seq"]  # CB_WBC publishes the last seq
    assert s is not None and s.accepted and s.mode_after == MODE_FAULT, text(s) if s else "-"
    assert len(session["nonces"]) == 1 and 0 not in session["nonces"]


def test_rejections_counted_and_key_never_leaked(session):
    assert session["rc"] == 0, session["out"]
    d = session["dir"]
    c = json.loads((d / "summary.json").read_text())["wbc_timing"]["commands"]
    assert c["CMD_AUTH_UNSIGNED"] == 1 and c["CMD_AUTH_BAD_SIG"] == 2, c
    assert c["CMD_AUTH_NONCE"] == 1 and c["CMD_AUTH_STALE"] == 1 and c["CMD_AUTH_REPLAY"] == 1
    assert c["CMD_AUTH_ESTOP"] == 1 and c["auth_rejected"] == 6
    k = session["key"]
    for f in d.iterdir():
        if f.name == "robot.key" or not f.is_file():
            continue
        b = f.read_bytes()
        assert k not in b and k.hex().encode() not in b and k.hex().upper().encode() not in b, f
