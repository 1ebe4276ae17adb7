"""Process supervision for HIL runs: start every part in its own process group, watch them,
and stop all of them on exit, on Ctrl-C, or as soon as one dies (no orphans).

Children also get PR_SET_PDEATHSIG(SIGTERM), so even a `kill -9` of the driver takes them
down with it.

Deaths are noticed at once: every part gets a pidfd (os.pidfd_open), which becomes readable
the moment the process exits; the driver waits on them together with the emulator's output
(`fds()`, `reap()`). A part whose death the scenario scripts (issue 11: faults `wbc_die`,
`joint_fw_die`; `expect_death`) is logged and the run goes on (the emulator keeps the
survivors running and the run is graded as usual); any other death of an essential part ends
the run with PartFailed, naming it.
"""
import ctypes
import os
import signal
import subprocess
import sys
import time

_PR_SET_PDEATHSIG = 1
try:
    _libc = ctypes.CDLL("libc.so.6", use_errno=True)
except OSError:  # pragma: no cover - non-glibc host
    _libc = None


def _child_setup():
    os.setpgrp()  # own group: Ctrl-C at the terminal reaches only the driver
    if _libc is not None:
        _libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


class PartFailed(RuntimeError):
    """A supervised process exited while the run needed it."""

    def __init__(self, name, code, log):
        self.name, self.code, self.log = name, code, log
        super().__init__(f"{name} exited with code {code} (log: {log})")


class Supervisor:
    def __init__(self, run_dir):
        self.run_dir = run_dir
        self.parts = []  # (name, Popen, logfile path, essential)
        self._old = {}
        self._pidfd = {}  # name -> pidfd (readable once the process has exited)
        self._expected = set()  # names whose death the scenario scripts
        self.deaths = []  # (name, returncode, monotonic time, expected), in order seen

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            self._old[sig] = signal.signal(sig, self._on_signal)
        return self

    def __exit__(self, *exc):
        self.stop_all()
        for sig, h in self._old.items():
            signal.signal(sig, h)
        return False

    def _on_signal(self, signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    def start(self, name, argv, env=None, essential=True, stdout=None):
        log = os.path.join(self.run_dir, name.split(" ")[0].replace("(", "") + ".log")
        if name.endswith(")"):
            log = os.path.join(self.run_dir, name.split("(")[1].rstrip(")") + ".log")
        logf = open(log, "wb")
        full_env = dict(os.environ)
        if env:
            full_env.update(env)
        p = subprocess.Popen(argv, stdout=stdout if stdout is not None else logf,
                             stderr=logf, stdin=subprocess.DEVNULL, env=full_env,
                             preexec_fn=_child_setup)
        self.parts.append((name, p, log, essential))
        try:
            self._pidfd[name] = os.pidfd_open(p.pid)
        except (AttributeError, OSError):  # pragma: no cover - old kernel: polled in reap()
            pass
        return p

    def expect_death(self, name):
        """`name` is scripted to die mid-run (a fault of the scenario): not a failure."""
        self._expected.add(name)

    def fds(self):
        """pidfds of the parts still running (for select/poll together with other fds)."""
        return [fd for n, fd in self._pidfd.items() if fd is not None]

    def reap(self):
        """Collect parts that have exited since the last call: logs each death into
        self.deaths and returns the new ones as (name, returncode, expected)."""
        new = []
        reaped = {n for n, *_ in self.deaths}
        for name, p, log, essential in self.parts:
            if name in reaped:
                continue
            rc = p.poll()
            if rc is None:
                continue
            fd = self._pidfd.get(name)
            if fd is not None:
                os.close(fd)
            self._pidfd[name] = None
            expected = name in self._expected
            self.deaths.append((name, rc, time.monotonic(), expected))
            new.append((name, rc, expected))
        return new

    def check(self):
        """Raise PartFailed if an essential part has failed (non-zero exit or a signal).
        Parts exit 0 only when the run was ended for them, which is not a failure."""
        for name, code, expected in self.reap():
            if expected:
                progress_line(f"hil: {name} died (exit {code}), as the scenario scripts: "
                              "the run goes on (the emulator keeps the others running)", final=True)
        for name, p, log, essential in self.parts:
            rc = p.poll()
            if rc is not None and rc != 0 and essential and name not in self._expected:
                raise PartFailed(name, rc, log)

    def wait(self, name, timeout):
        for n, p, log, _ in self.parts:
            if n == name:
                try:
                    return p.wait(timeout=timeout)
                except subprocess.TimeoutExpired:
                    return None
        raise KeyError(name)

    def mark_done(self, name):
        """`name` may now exit without that being a failure."""
        self.parts = [(n, p, l, e and n != name) for n, p, l, e in self.parts]

    def died_as_scripted(self, name):
        """True if `name` exited and its death was scripted."""
        return name in self._expected and any(n == name for n, *_ in self.deaths)

    def stop_all(self, grace_s=2.0):
        live = [(n, p) for n, p, _, _ in self.parts if p.poll() is None]
        for _, p in live:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + grace_s
        for _, p in live:
            try:
                p.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait()
        for name, fd in list(self._pidfd.items()):
            if fd is not None:
                os.close(fd)
                self._pidfd[name] = None


def free_port():
    import socket
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def progress_line(text, final=False):
    if sys.stdout.isatty():
        sys.stdout.write("\r\033[K" + text + ("\n" if final else ""))
    else:
        sys.stdout.write(text + "\n")
    sys.stdout.flush()
