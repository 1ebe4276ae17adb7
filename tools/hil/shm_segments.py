"""Shared-memory segments of HIL runs in /dev/shm (issue 21 section 4, docs/faults.md "Local
host"): private CAN bus namespaces with unpredictable names, the reclaim of dead runs'
segments, and the interactive run's lock file.

A run's private buses are /dev/shm/cb_vbus_<ns>.<bus> with ns = r<pid>-<48 random bits> (the
launching run.py's pid, so that a dead owner is recognisable; the random part, so that no other
process can guess the name and create the segment first), its lockstep segment
/dev/shm/cb_hil_<pid>. The firmware creates the bus segments 0600 and joins only segments of
this user with no group/other bits (firmware/port/vbus/cb_can_vbus.c). A run removes its
segments at exit; a run killed with SIGKILL cannot, so every run's start reclaims the
segments whose owner pid is dead (`reclaim_dead`): nothing of a killed run survives the next
start."""
import os
import re
import secrets

SHM = "/dev/shm"
_OWNED = [re.compile(r"^cb_vbus_r(\d+)(?:-[0-9a-f]+)?\.[A-Za-z0-9_-]+$"),
          re.compile(r"^cb_hil_(\d+)$")]
LOCK_PATH = "/tmp/cb_hil.lock"


def new_namespace(pid=None):
    """A private CAN namespace, [A-Za-z0-9_-]{1,24} (CB_CAN_NS): r<pid>-<12 hex digits>."""
    return "r%d-%s" % (os.getpid() if pid is None else pid, secrets.token_hex(6))


def owner_pid(name):
    """The owning run's pid of a /dev/shm entry name, or None if it is not a run's segment."""
    for rx in _OWNED:
        m = rx.match(name)
        if m:
            return int(m.group(1))
    return None


def pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process: alive
    return True


def reclaim_dead(shm_dir=SHM):
    """Unlinks this user's run segments whose owner pid is gone. Returns the names removed.
    Another user's entries, symbolic links and live owners' segments are left alone."""
    removed = []
    me = os.geteuid()
    try:
        names = os.listdir(shm_dir)
    except FileNotFoundError:
        return removed
    for n in sorted(names):
        pid = owner_pid(n)
        if pid is None or pid == os.getpid() or pid_alive(pid):
            continue
        path = os.path.join(shm_dir, n)
        try:
            st = os.lstat(path)
        except FileNotFoundError:
            continue
        if st.st_uid != me or not _is_reg(st.st_mode):
            continue
        try:
            os.unlink(path)
            removed.append(n)
        except FileNotFoundError:
            pass
    return removed


def _is_reg(mode):
    import stat
    return stat.S_ISREG(mode)


def open_lock(path=LOCK_PATH):
    """The interactive run's lock file, opened without following a symbolic link
    (O_NOFOLLOW) and only if it is a regular file of this user; None otherwise (the caller
    then takes private buses). The file object holds the flock."""
    import stat
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK |
                     os.O_CLOEXEC, 0o600)
    except OSError:
        return None  # a symlink (ELOOP), another user's file (EACCES), ...
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode) or st.st_uid != os.geteuid():
        os.close(fd)
        return None
    return os.fdopen(fd, "w")
