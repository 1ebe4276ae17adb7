"""End to end over a real LCM hub on loopback: cb_lcm_hub (the project's tcpq hub,
docs/lcm.md) started and stopped by the test on a free port, C publisher (liblcm 1.3.1, cb_tlm_demo: telemetry ring +
command state machine), Python client (lcm 1.5.3) sending commands and reading acks, and
lcm-logger (liblcm-bin 1.3.1) recording a log that cblog decodes with the generated types."""
import math
import os
import re
import subprocess
import time

import numpy as np

HERE = os.path.dirname(__file__)
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
from cbtools.lcm import cbhub
from cbtools.lcm import cblog
from cbtools.lcm import lcmtypes as cblcm
import lcm  # noqa: E402

DEMO = os.path.join(ROOT, "build", "rel", "bin", "cb_tlm_demo")


def _stats(stdout):
    line = [l for l in stdout.splitlines() if l.startswith("cb_tlm_demo:")][-1]
    return {k: v for k, v in re.findall(r"(\w+)=(\S+)", line)}


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie still answers kill 0; check its state
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_channel_names_match_c_header():
    text = open(os.path.join(ROOT, "firmware", "telemetry", "tlm_channels.h")).read()
    c = dict(re.findall(r'#define\s+TLM_CH_\w+\s+"(\w+)"\s*/\*\*<\s*cblcm\.(\w+)', text))
    assert c == {ch: cls.__name__ for ch, cls in cblog.CHANNELS.items()}
    assert re.search(r'TLM_DEFAULT_URL "tcpq://127.0.0.1:7700"', text)
    assert cblog.DEFAULT_URL == "tcpq://127.0.0.1:7700"


def _cmd(t_us, seq, mode=0, arm=False, mask=0, **kw):
    c = cblcm.command()
    c.t_us, c.seq, c.mode, c.set_mask = t_us, seq, mode, mask
    c.arm_key = cblcm.command.ARM_KEY if arm else 0
    c.task_link = [-1] * 4
    for k, v in kw.items():
        setattr(c, k, v)
    return c


def test_tcpq_round_trip_commands_acks_and_log(tmp_path):
    logpath = str(tmp_path / "run.lcmlog")
    hub = cbhub.Hub(out_path=str(tmp_path / "hub.out")).start()
    hub_pid = hub.proc.pid
    try:
        logger = cbhub.Logger(hub.url, logpath).start()
        logger_pid = logger.proc.pid
        demo = subprocess.Popen([DEMO, "--url", hub.url, "--seconds", "4", "--realtime"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        lc = lcm.LCM(hub.url)
        acks, wbc = [], []
        lc.subscribe("CB_CMD_ACK", lambda ch, d: acks.append(cblcm.command_ack.decode(d)))
        lc.subscribe("CB_WBC", lambda ch, d: wbc.append(cblcm.wbc_state.decode(d)))
        deadline = time.monotonic() + 10
        while not wbc and time.monotonic() < deadline:
            lc.handle_timeout(50)
        assert wbc, "no CB_WBC from the C publisher"
        M = cblcm.command
        plan = [  # (command factory given sim time, expect accepted, expected reason)
            (lambda t: _cmd(t, 1, mask=M.SET_GAINS, kp_com_N_m=[100, math.nan, 5000]), 0, 2),
            (lambda t: _cmd(t, 2, mode=9, arm=True), 0, 4),
            (lambda t: _cmd(t, 3, mode=M.MODE_GCOMP), 0, 7),
            (lambda t: _cmd(t, 4, mode=M.MODE_GCOMP, arm=True), 1, 0),
            (lambda t: _cmd(t, 5, mode=M.MODE_BALANCE, mask=M.SET_COM,
                            com_target_w=[0.5, 0.0, 0.85]), 0, 9),
            (lambda t: _cmd(t, 6, mode=M.MODE_BALANCE, mask=M.SET_COM,
                            com_target_w=[0.02, 0.0, 0.85]), 1, 0),
        ]
        for make, want_acc, want_reason in plan:
            n0 = len(acks)
            while lc.handle_timeout(0) > 0:  # one message per call: drain to the newest t_us
                pass
            n0 = len(acks)
            lc.publish("CB_CMD", make(wbc[-1].t_us).encode())
            deadline = time.monotonic() + 5
            while len(acks) == n0 and time.monotonic() < deadline:
                lc.handle_timeout(20)
            assert len(acks) == n0 + 1, "no CB_CMD_ACK"
            a = acks[-1]
            txt = cblog.text(a.text)
            assert bool(a.accepted) == bool(want_acc), txt
            assert a.reason == want_reason, txt
        assert "kp_com_N_m[1]" in cblog.text(acks[0].text)
        assert "outside support hull" in cblog.text(acks[4].text)
        n_wbc = len(wbc)
        deadline = time.monotonic() + 5
        while (len(wbc) < n_wbc + 3) and time.monotonic() < deadline:
            lc.handle_timeout(20)
        assert wbc[-1].mode == M.MODE_BALANCE
        out, err = demo.communicate(timeout=30)
        assert demo.returncode == 0, err
        st = _stats(out)
        assert st["mode"] == "BALANCE" and int(st["commands"]) == 6
        # Everything the ring accepted went out over tcpq, without an error. Losses are not
        # graded to zero: the ring drops rather than block the 1 kHz loop when its side thread
        # is starved past ~128 ms (TLM_QUEUE_LEN), by design; session 8's soak hit it beside a
        # 2-worker campaign at load 7 (133 dropped; idle runs lose none). Graded: the
        # accounting, and a bound only a broken path reaches. unsent: popped before the tcpq
        # connection was up (the same starvation, at start).
        pushed, ring_dropped, unsent = int(st["pushed"]), int(st["dropped"]), int(st["unsent"])
        lost = ring_dropped + unsent  # never reached the hub
        print(f"cb_tlm_demo: pushed {pushed}, dropped {ring_dropped}, unsent {unsent}, "
              f"load {os.getloadavg()[0]:.1f}")
        assert int(st["publish_errors"]) == 0, st
        assert int(st["published"]) + unsent == pushed and int(st["published"]) > 1000, st
        assert lost <= 0.25 * (pushed + ring_dropped), st
        assert err.count("REJECTED") == 4 and err.count("ACCEPTED") == 2  # logged
        time.sleep(0.3)  # logger flush interval is 50 ms
        logger.stop()
        assert not _alive(logger_pid)
    finally:
        hub.stop()
    assert not _alive(hub_pid), "hub left running"
    assert not cbhub._port_open(hub.port)

    log = cblog.load(logpath)
    for ch in ("CB_STATE", "CB_WBC", "CB_JOINTS", "CB_TRUTH", "CB_CMD", "CB_CMD_ACK"):
        assert ch in log, ch
    s = log["CB_STATE"]
    assert s["q_rad"].shape[1:] == (34,)
    # every 10th 1 ms tick, in order; a gap only where a message was lost (counted above)
    steps = np.diff(s.t_us)
    assert np.all(steps > 0) and np.all(steps % 10000 == 0), steps
    assert int((steps // 10000 - 1).sum()) <= lost
    t = s.t_us * 1e-6
    k = np.arange(34)
    ref = 0.05 * np.sin(2 * np.pi * 0.5 * t[:, None] + 0.1 * k[None, :])
    np.testing.assert_allclose(s["q_rad"], ref, rtol=0, atol=1e-15)  # C-encoded doubles exact
    assert log["CB_WBC"]["f_S_des_N"].shape[1:] == (8, 3)
    np.testing.assert_allclose(log["CB_WBC"]["f_S_des_N"][:, :, 2].sum(axis=1),
                               -93.7 * 9.81, rtol=1e-12)
    ack = log["CB_CMD_ACK"]
    assert list(ack["seq"]) == [1, 2, 3, 4, 5, 6]
    assert list(ack["accepted"]) == [False, False, False, True, False, True]
    assert "unknown mode 9" in ack["text_str"][1]
    assert list(log["CB_CMD"]["seq"]) == [1, 2, 3, 4, 5, 6]
    modes = log["CB_WBC"]["mode"]
    assert set(np.unique(modes)) == {1, 3, 4} and modes[0] == 1 and modes[-1] == 4
    assert np.all(np.diff(modes) >= 0)


def test_push_never_blocks_with_hub_stopped(tmp_path):
    """SIGSTOP the hub (it stops reading; the C side thread blocks in send()). The 1 kHz loop
    pushing 4 messages per tick at full rate keeps its timing; drops are counted."""
    with cbhub.Hub() as hub:
        demo = subprocess.Popen([DEMO, "--url", hub.url, "--seconds", "3", "--realtime",
                                 "--div", "1", "--no-rx"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(0.5)
        hub.pause()
        t0 = time.monotonic()
        out, err = demo.communicate(timeout=30)
        wall = time.monotonic() - t0
        hub.resume()
    st = _stats(out)
    assert demo.returncode == 0
    assert int(st["dropped"]) > 1000, st          # the ring filled and dropped
    assert int(st["published"]) > 0
    # never blocked: every one of the 3000 ticks ran and the loop ended while the hub was still
    # stopped (a blocking push would hang until the resume after communicate: its 30 s timeout).
    # Its timing is a benchmark (bench_tlm_push, docs/performance.md), not asserted here: wall
    # bounds flaked at load 30 on the shared 2-core machine (issue 16)
    assert int(st["ticks"]) == 3000, st
    assert st["stop"] in ("CB_OK", "CB_ERR_TIMEOUT"), st  # the side thread: bounded stop
    print(f"\nhub stopped: push p50={st['push_ns_p50']} ns p99={st['push_ns_p99']} ns "
          f"max={st['push_ns_max']} ns dropped={st['dropped']} published={st['published']} "
          f"loop {st['seconds_wall']} s, all {wall:.2f} s")
