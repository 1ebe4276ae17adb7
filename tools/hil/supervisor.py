"""Process supervision for HIL runs: start every part in its own process group, watch them,
and stop all of them on exit, on Ctrl-C, or as soon as one dies (no orphans).

Children also get PR_SET_PDEATHSIG(SIGTERM), so even a `kill -9` of the driver takes them
down with it.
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
        return p

    def check(self):
        """Raise PartFailed if an essential part has failed (non-zero exit or a signal).
        Parts exit 0 only when the run was ended for them, which is not a failure."""
        for name, p, log, essential in self.parts:
            rc = p.poll()
            if rc is not None and rc != 0 and essential:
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
