"""Issue 21 section 4: a run's /dev/shm segments. Private CAN namespaces are unpredictable, a
run killed with SIGKILL leaves nothing in /dev/shm once the next run starts (the reclaim of
dead owners' segments), and the interactive lock file is not followed through a symlink.
The firmware side (0600 segments, refusing another user's or a wider mode) is the cmocka
test tests/can/test_can_port.c test_vbus_segment_mode_and_owner."""
import os
import re
import signal
import subprocess
import sys
import time

from cbtools.hil import shm_segments as S

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCEN = os.path.join(ROOT, "tests", "hil", "scenarios", "fault_wbc_die.json")


def _dead_pid():
    p = subprocess.Popen(["true"])
    p.wait()
    return p.pid


def test_namespace_is_unpredictable_and_valid():
    a, b = S.new_namespace(), S.new_namespace()
    assert a != b
    for ns in (a, b):
        assert re.fullmatch(r"[A-Za-z0-9_-]{1,24}", ns), ns  # cb_can_vbus.c's rule
        assert S.owner_pid("cb_vbus_%s.r_leg" % ns) == os.getpid()
    assert S.owner_pid("cb_hil_123") == 123
    assert S.owner_pid("cb_vbus_r_leg") is None  # the default buses belong to no run


def test_reclaim_removes_only_dead_owners_segments(tmp_path):
    dead = _dead_pid()
    names = {"dead": "cb_vbus_r%d-00aa11bb22cc.r_leg" % dead, "dead_old": "cb_vbus_r%d.l_leg" % dead,
             "dead_ls": "cb_hil_%d" % dead, "live": "cb_vbus_r%d-0123456789ab.r_leg" % os.getppid(),
             "default": "cb_vbus_r_leg", "other": "cb_vbus_rx.r_leg"}
    for n in names.values():
        (tmp_path / n).write_bytes(b"x")
    os.symlink(tmp_path / names["live"], tmp_path / ("cb_hil_%d" % (dead + 1 if dead < 4194303 else 2)))
    foreign = None
    if os.geteuid() == 0:  # another user's dead segment: not ours to remove
        foreign = "cb_vbus_r%d-ffffffffffff.l_arm" % dead
        (tmp_path / foreign).write_bytes(b"x")
        os.chown(tmp_path / foreign, 65534, 65534)
    removed = S.reclaim_dead(str(tmp_path))
    assert sorted(removed) == sorted([names["dead"], names["dead_old"], names["dead_ls"]])
    left = set(os.listdir(tmp_path))
    assert {names["live"], names["default"], names["other"]} <= left
    if foreign:
        assert foreign in left


def test_lock_file_is_not_followed_through_a_symlink(tmp_path):
    target = tmp_path / "victim"
    target.write_text("keep")
    link = tmp_path / "cb_hil.lock"
    os.symlink(target, link)
    assert S.open_lock(str(link)) is None
    assert target.read_text() == "keep"
    fifo = tmp_path / "fifo.lock"
    os.mkfifo(fifo)
    assert S.open_lock(str(fifo)) is None  # O_NONBLOCK: no hang, and not a regular file
    f = S.open_lock(str(tmp_path / "ok.lock"))
    assert f is not None
    f.close()
    assert (os.stat(tmp_path / "ok.lock").st_mode & 0o777) == 0o600


def test_sigkilled_run_leaves_nothing_in_dev_shm(tmp_path):
    """A real isolated run killed with SIGKILL while its buses exist; its firmware and
    emulator go with it (PDEATHSIG); the next run's start removes the segments."""
    before = set(os.listdir("/dev/shm"))
    p = subprocess.Popen([sys.executable, os.path.join(ROOT, "tools", "hil", "run.py"),
                          "--scenario", SCEN, "--short", "--isolated", "--lean", "--quiet",
                          "--run-dir", str(tmp_path / "run")],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    mine = []
    t0 = time.time()
    while time.time() - t0 < 60 and len(mine) < 6:  # 5 buses + the lockstep segment
        mine = [n for n in os.listdir("/dev/shm") if S.owner_pid(n) == p.pid]
        time.sleep(0.05)
    assert len(mine) == 6, mine
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    t0 = time.time()
    while time.time() - t0 < 15:  # PDEATHSIG takes the firmware and the emulator down
        r = subprocess.run(["pgrep", "-f", "--run-dir %s" % (tmp_path / "run")],
                           capture_output=True, text=True)
        if not r.stdout.split():
            break
        time.sleep(0.2)
    left = [n for n in os.listdir("/dev/shm") if S.owner_pid(n) == p.pid]
    assert left, "the killed run could not clean up: its segments are still there"
    removed = S.reclaim_dead()  # what every run's start does
    assert set(left) <= set(removed)
    assert [n for n in os.listdir("/dev/shm") if S.owner_pid(n) == p.pid] == []
    assert not [n for n in set(os.listdir("/dev/shm")) - before if S.owner_pid(n) == p.pid]
