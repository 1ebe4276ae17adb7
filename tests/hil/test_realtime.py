"""REALTIME=1 (issue 24, docs/performance.md "Real time"): a short --realtime run has the WBC's
real-time loop statistics in summary.json's `realtime` section, with its set-up reported and
consistent counts. Real-time figures vary with the machine's load, so this asserts structure
and consistency (counts add up, p50 <= p99 <= p99.9 <= max, the emulator's WBC ticks = the
loop's ticks), not timing bounds; the figures themselves are `make bench-rt`'s."""
import json
import os
import re
import shutil
import subprocess

import pytest

from hilrun import ENV, ROOT, RUN

DURATION_S = 1.0
#: the whole run without CAP_SYS_NICE and CAP_IPC_LOCK: SCHED_FIFO and mlockall refused
NO_PERM = ["setpriv", "--bounding-set", "-sys_nice,-ipc_lock", "--inh-caps",
           "-sys_nice,-ipc_lock"]


@pytest.mark.parametrize("perm", ["as_permitted", "refused"])
def test_realtime_section(tmp_path, perm):
    if perm == "refused" and (os.geteuid() != 0 or not shutil.which("setpriv")):
        pytest.fail("the refused case drops root's capabilities with setpriv: needs root and "
                    "setpriv (util-linux)")
    scen = json.loads(open(os.path.join(ROOT, "hil", "scenarios", "interactive.json")).read())
    scen.update({"name": "rt_short", "short_duration_s": DURATION_S})
    sp = tmp_path / "rt_short.json"
    sp.write_text(json.dumps(scen))
    d = tmp_path / "run"
    p = subprocess.run((NO_PERM if perm == "refused" else []) + RUN + [
        "--scenario", str(sp), "--short", "--realtime", "--run-dir", str(d), "--quiet",
        "--no-plots", "--isolated"], capture_output=True, text=True, timeout=600, env=ENV)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    s = json.loads((d / "summary.json").read_text())
    rt = s["realtime"]
    assert "error" not in rt, rt
    # set-up: each of affinity, mlockall, scheduling said on one line, granted or refused
    setup = " | ".join(rt["setup"])
    assert re.search(r"pinned to CPU \d+|affinity to CPU \d+ refused", setup), setup
    assert re.search(r"mlockall.*(locked|refused)", setup), setup
    assert re.search(r"SCHED_FIFO priority \d+( refused)?", setup), setup
    assert rt["sched"] in ("SCHED_FIFO", "SCHED_OTHER")
    if perm == "refused":  # one clear line each, and the run went on
        assert "SCHED_FIFO priority 80 refused (Operation not permitted): running under " \
               "SCHED_OTHER" in setup, setup
        assert rt["sched"] == "SCHED_OTHER" and rt["priority"] == 0 and not rt["mlockall"]
    assert ("refused" not in setup.split("SCHED_FIFO")[1]) == (rt["sched"] == "SCHED_FIFO")
    assert rt["period_us"] == 1000
    # counts add up: every tick the emulator handed over was run and timed once
    wbc_ticks = int(re.search(r"wbc_ticks=(\d+)", s["emulator_done"]).group(1))
    assert rt["ticks"] == wbc_ticks == rt["compute"]["n"]
    assert abs(rt["ticks"] - DURATION_S * 1000) <= 1
    assert rt["sleeps"] == rt["wake_latency"]["n"] in (rt["ticks"] - 1, rt["ticks"])
    assert rt["input_wait"]["n"] == rt["ticks"] - 1
    assert rt["sleep_errors"] == 0
    # an overrun skips at least one deadline, a tick in time none
    assert 0 <= rt["overruns_input_late"] <= rt["overruns"] <= rt["ticks"]
    assert rt["skipped_deadlines"] >= rt["overruns"]
    assert (rt["skipped_deadlines"] == 0) == (rt["overruns"] == 0)
    for k in ("wake_latency", "input_wait", "compute"):
        h = rt[k]
        assert 0 <= h["p50_us"] <= h["p99_us"] <= h["p999_us"] <= h["max_us"], (k, h)
        assert 0 <= h["mean_us"] <= h["max_us"] and 0 <= h["overflow"] <= h["n"]
    # the image's own tick timing (timing.json, no scripted overrun here) saw the same ticks
    assert s["wbc_timing"]["wbc_tick"]["n"] == rt["ticks"]


@pytest.mark.parametrize("bad", [["--rt-prio", "0"], ["--rt-prio", "100"], ["--rt-prio", "8x"],
                                 ["--rt-cpu", "-1"], ["--rt-cpu", str(os.cpu_count() or 1)]])
def test_bad_rt_arguments_are_refused(bad):
    """An out-of-range priority or CPU is a usage error (exit 2) before anything starts."""
    wbc = os.path.join(ROOT, "build", os.environ.get("VARIANT", "rel"), "bin", "cb_wbc_fw")
    p = subprocess.run([wbc, "--shm", "/cb_rt_badarg", "--realtime", *bad], capture_output=True,
                       text=True, timeout=30)
    assert p.returncode == 2 and "usage: cb_wbc_fw" in p.stderr and "--rt-prio 1..99" in p.stderr
