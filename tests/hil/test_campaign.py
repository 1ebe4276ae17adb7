"""The campaign engine (tools/hil/campaign.py) on a Dask LocalCluster: four isolated HIL runs
(real firmware over CAN, private buses), killed after the first result and resumed: the
resumed campaign reruns only what is missing, and the kill leaves no HIL process behind."""
import csv
import os
import signal
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CAMPAIGN = [sys.executable, os.path.join(ROOT, "tools", "hil", "campaign.py"),
            os.path.join(ROOT, "hil", "campaigns", "test_resume.yaml"), "--workers", "2"]


def hil_processes(out):
    p = subprocess.run(["pgrep", "-f", f"--run-dir {out}"], capture_output=True, text=True)
    return [x for x in p.stdout.split() if int(x) != os.getpid()]


def dead_run_segments(names):
    from cbtools.hil import shm_segments as S
    return sorted(n for n in names if S.owner_pid(n) is not None and not S.pid_alive(S.owner_pid(n)))


def test_campaign_kill_and_resume(tmp_path):
    out = tmp_path / "camp"
    shm_before = set(os.listdir("/dev/shm"))
    proc = subprocess.Popen(CAMPAIGN + ["--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    first = None
    t0 = time.time()
    for line in proc.stdout:  # wait for the first finished run, then kill the whole campaign
        if "1/4 runs done" in line:
            first = line
            break
        assert time.time() - t0 < 240, "no run finished in 4 minutes"
    assert first, "campaign ended before reporting a run"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    time.sleep(3.0)  # PDEATHSIG: the runs of the killed campaign stop
    assert hil_processes(out) == []
    killed = dead_run_segments(set(os.listdir("/dev/shm")) - shm_before)  # the killed runs'
    done = [d for d in (out / "runs").iterdir() if (d / "summary.json").exists()]
    assert 1 <= len(done) < 4
    p = subprocess.run(CAMPAIGN + ["--out", str(out)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    assert f"4 runs ({len(done)} reused), 0 errors" in p.stdout
    # nothing of the killed campaign is left in /dev/shm: the resumed runs' starts reclaimed it
    # (issue 21 section 4; before, each killed run left its five 786 KB bus segments)
    left = set(os.listdir("/dev/shm"))
    assert [n for n in killed if n in left] == [], killed
    assert dead_run_segments(left - shm_before) == []
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert len(rows) == 4 and all(r["passed"] == "True" for r in rows)
    assert len({r["hash"] for r in rows}) == 4
    # every run folder keeps the scenario it ran, to reproduce it alone
    for r in rows:
        assert (out / "runs" / r["hash"] / "scenario.json").exists()
    assert "| 300 | 250 | PASS |" in (out / "report.md").read_text()
