"""Live interaction with a running HIL (docs/viewer.md): a CB_PUSH published by an outside LCM
client during a short REALTIME run acts in the emulator at the commanded time (the truth
shows the force from that step on, +-1 emulator step), a CB_CMD from the command CLI is
answered, and the run's LCM log holds every channel at its documented rate."""
import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
from cbtools.lcm import cbhub
from cbtools.lcm import cblog
from cbtools.hil import live

H_S = 0.0002  # emulator step (CB_JOINT_PERIOD_US)
DURATION_S = 5.0  # 2.5 s of margin for the push (below) and its 0.3 s
RATES = {"CB_STATE": 1000.0, "CB_WBC": 1000.0, "CB_JOINTS": 100.0, "CB_TRUTH": 200.0}


def truth_cols(d):
    meta = json.loads((d / "truth.json").read_text())
    raw = np.fromfile(d / "truth.bin").reshape(-1, meta["n_cols"])
    cols, i = {}, 0
    for name, k in meta["columns"]:
        cols[name] = raw[:, i:i + k]
        i += k
    return cols


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """A 5 s REALTIME run of the interactive scenario (every tick recorded), with one live
    push and one live command sent from this process."""
    tmp = tmp_path_factory.mktemp("live")
    scen = json.loads(open(os.path.join(ROOT, "hil", "scenarios", "interactive.json")).read())
    scen.update({"short_duration_s": DURATION_S, "record_divisor": 1})
    sp = tmp / "interactive_rec1.json"
    sp.write_text(json.dumps(scen))
    d = tmp / "run"
    with cbhub.Hub() as hub:
        proc = subprocess.Popen(
            [sys.executable, os.path.join(ROOT, "tools", "hil", "run.py"), "--scenario", str(sp),
             "--short", "--realtime", "--run-dir", str(d), "--quiet", "--no-plots",
             "--lcm-url", hub.url], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            from cbtools.lcm.lcmtypes import truth
            lc = live.connect(hub.url)
            first = None
            deadline = time.monotonic() + 900  # may wait for other HIL runs (one at a time)
            while first is None and time.monotonic() < deadline and proc.poll() is None:
                first = live.wait_for(lc, "CB_TRUTH", truth.decode,
                                      pred=lambda m: m.t_us >= 1_000_000, timeout=1.0)
            assert first is not None, "no CB_TRUTH from the run"
            # newest simulated time seen (the hub may deliver late on a loaded machine)
            newest = [first.t_us]
            sub = lc.subscribe("CB_TRUTH", lambda ch, b: newest.append(truth.decode(b).t_us))
            live.handle_for(lc, 0.3)
            lc.unsubscribe(sub)
            # commanded start: 2.5 s of simulated time ahead of it, on a step boundary (the
            # hub's delivery delay both ways must fit in it; 1.5 s was seen too short at load 20+)
            t_push = round((max(newest) * 1e-6 + 2.5) / H_S) * H_S
            from cbtools.hil import push as pushtool
            args = pushtool.parse_args(["--at", "chest", "--dir", "back", "--force", "80",
                                        "--duration", "0.3", "--profile", "step",
                                        "--t", f"{t_push:.4f}"])
            plan = pushtool.plan(args)
            pushtool.send(lc, plan, seq=7)
            # a retry, with its reason: the CLI stamps the WBC's time as the hub delivers it,
            # and at load 10-35 the Java hub was seen 1.7 s behind the WBC's telemetry (the
            # firmware's freshness window is 500 ms). Up to 3 calls while the run lasts.
            for _ in range(3):
                cmd = subprocess.run(
                    [sys.executable, os.path.join(ROOT, "tools", "hil", "cmd.py"),
                     "gains", "400", "300", "5000", "500", "--url", hub.url,
                     "--key", str(d / "robot.key"),  # the run's key (issue 11)
                     "--timeout", "30"],  # wall-clock: acks came > 3 s late at load 25-35
                    capture_output=True, text=True, timeout=150)
                if cmd.returncode == 0 or "stale t_us" not in cmd.stdout + cmd.stderr \
                        or proc.poll() is not None:
                    break
            out, _ = proc.communicate(timeout=600)
        finally:
            if proc.poll() is None:
                proc.kill()
    return {"dir": d, "rc": proc.returncode, "out": out, "t_push": t_push, "plan": plan,
            "cmd": cmd}


def test_run_passes_with_live_input(session):
    assert session["rc"] == 0, session["out"]
    assert session["cmd"].returncode == 0, session["cmd"].stdout + session["cmd"].stderr
    assert "ACCEPTED" in session["cmd"].stdout


def test_live_push_acts_at_the_commanded_time(session):
    d, t0 = session["dir"], session["t_push"]
    tr = truth_cols(d)
    t = tr["t_s"][:, 0]
    f = tr["ext_force_w"]
    on = np.nonzero(np.linalg.norm(f, axis=1) > 1e-9)[0]
    assert on.size, "the push never appeared in the truth"
    # row t holds the force that acted during the step [t - h, t)
    t_first, t_last = t[on[0]] - H_S, t[on[-1]] - H_S
    assert abs(t_first - t0) <= H_S + 1e-9, (t_first, t0)
    assert abs(t_last - (t0 + 0.3 - H_S)) <= H_S + 1e-9, (t_last, t0)
    np.testing.assert_allclose(f[on[1]], session["plan"]["force"], atol=1e-9)  # step profile
    rec = [json.loads(x) for x in (d / "live_pushes.jsonl").read_text().splitlines()]
    assert rec[0]["received_t_s"] <= t0, "arrived after its start time: the test's margin"
    assert len(rec) == 1 and rec[0]["link_name"] == "chest" and rec[0]["profile"] == "step"


def test_lcm_log_has_every_channel_at_its_rate(session):
    """Graded in simulated time. Every message the WBC and the emulator published is in the log
    (the run hands over to the logger on counts: issue 16, at load 10-35 a sleep lost the log's
    first or last seconds), and each channel's stamps sit on its rate's grid, one per period.
    A message the firmware could not publish is counted by it: its telemetry queue never makes
    the 1 ms loop wait, so on a starved machine (load 25-35 on 2 cores, the run at RTF 0.1-0.8)
    it drops messages, and then logged + dropped must still make up every period."""
    s = json.loads((session["dir"] / "summary.json").read_text())
    lcm_log = s["lcm_log"]
    assert lcm_log["complete"] and lcm_log["expected_from_parts"] > 0, lcm_log
    log = cblog.load(str(session["dir"] / "lcm.log"))
    for ch in ("CB_STATE", "CB_WBC", "CB_JOINTS", "CB_TRUTH", "CB_CMD_ACK", "CB_PUSH", "CB_CMD"):
        assert ch in log, f"{ch} missing from the LCM log ({log.keys()})"
    n_periods = {}
    for ch, hz in RATES.items():
        t = log[ch].t_us
        period = round(1e6 / hz)
        assert np.all(t % period == 0), (ch, t[t % period != 0][:5])  # on the rate's grid
        assert np.all(np.diff(t) > 0), ch                              # one message per period
        assert t[0] >= 0 and t[-1] <= DURATION_S * 1e6, (ch, t[0], t[-1])  # truth: end of step
        n_periods[ch] = round(DURATION_S * hz)
        assert len(t) <= n_periods[ch]
    # what the WBC and the emulator sent (CB_FAULT may come from either) is what was logged
    parts = lcm_log["parts"]
    sent = ("CB_STATE", "CB_WBC", "CB_JOINTS", "CB_CMD_ACK", "CB_TRUTH", "CB_FAULT")
    logged = sum(len(log[ch].t_us) for ch in sent if ch in log)
    assert logged == sum(c["published"] for c in parts.values()), (logged, parts)
    for part, periodic in (("wbc", ("CB_STATE", "CB_WBC", "CB_JOINTS")), ("emulator", ("CB_TRUTH",))):
        c = parts[part]
        assert c["published"] == c["pushed"], (part, c)  # the side thread sent all it queued
        # what it tried to send: one message per period of each channel; the rest of the drops
        # can only be acks and fault reports (a handful in this run)
        missing = sum(n_periods[ch] - len(log[ch].t_us) for ch in periodic)
        assert missing <= c["dropped"] <= missing + 16, (part, missing, c)
        if c["dropped"]:
            print(f"{part}: {c['dropped']} telemetry messages dropped (load {os.getloadavg()})")
    truth = log["CB_TRUTH"]
    active = truth.push_active.astype(bool)
    assert active.any() and (truth.push_link[active] == session["plan"]["link"]).all()
    wbc = log["CB_WBC"]
    assert (wbc.cycle_time_ns > 0).all() and np.median(wbc.cycle_time_ns) < 1_000_000


def test_summary_has_loop_timing(session):
    s = json.loads((session["dir"] / "summary.json").read_text())
    tm = s["wbc_timing"]["wbc_step"]
    assert tm["n"] == 1000 * DURATION_S and 0 < tm["p50_us"] <= tm["p99_us"] <= tm["max_us"] + 1
    assert (session["dir"] / "replay.html").exists()
