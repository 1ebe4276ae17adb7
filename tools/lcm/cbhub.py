"""Start/stop the LCM TCP hub and lcm-logger for a CB run.

The hub is the project's cb_lcm_hub (tools/lcm/cb_lcm_hub.c: LCM's tcpq protocol, a relay
that never waits on a slow reader); CB_LCM_HUB=java selects LCM's own lcm.lcm.TCPService
instead, whose relay writes synchronously to every reader (docs/lcm.md "The hub").
Loopback only: the hub listens on 127.0.0.1, clients use tcpq://127.0.0.1:PORT.

Python API (tests, run scripts):

    from cbtools.lcm.cbhub import Hub, Logger
    with Hub() as hub:                          # free loopback port, killed on exit
        with Logger(hub.url, "run.lcmlog"):     # returns once the logger records
            ...                                 # run processes with LCM_DEFAULT_URL=hub.url

Command line (the integrator's run driver):

    python tools/lcm/cbhub.py hub-start  --port 7700 --dir build/run/x   # prints the URL
    python tools/lcm/cbhub.py log-start  --url tcpq://127.0.0.1:7700 --out build/run/x/run.lcmlog --dir build/run/x
    ...
    python tools/lcm/cbhub.py log-stop   --dir build/run/x
    python tools/lcm/cbhub.py hub-stop   --dir build/run/x

Each *-start writes DIR/{hub,logger}.pid (the process-group id) and DIR/{hub,logger}.out;
*-stop signals that process group (SIGTERM for the hub, SIGINT so lcm-logger closes the file)
and waits, escalating to SIGKILL. A process started through the API also gets
PR_SET_PDEATHSIG, so it dies with the Python process that started it.
"""
from __future__ import annotations

import argparse
import atexit
import ctypes
import os
import signal
import socket
import subprocess
import sys
import time
from typing import Optional

LCM_JAR = "/usr/share/java/lcm.jar"
ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
LCM_LOGGER = "lcm-logger"
PROBE_CHANNEL = "CB_LOG_PROBE"


def hub_command(port: int, kind: Optional[str] = None) -> list:
    """The hub's command line: cb_lcm_hub from this tree's build, or (kind "java", default
    $CB_LCM_HUB) LCM's Java TCPService."""
    kind = kind or os.environ.get("CB_LCM_HUB", "cb")
    if kind == "java":
        return ["java", "-Xmx64m", "-Djava.net.preferIPv4Stack=true", "-cp", LCM_JAR,
                "lcm.lcm.TCPService", str(port)]
    if kind != "cb":
        raise RuntimeError(f"CB_LCM_HUB must be 'cb' or 'java', not {kind!r}")
    exe = os.path.join(ROOT, "build", os.environ.get("VARIANT", "rel"), "bin", "cb_lcm_hub")
    if not os.access(exe, os.X_OK):
        raise RuntimeError(f"{exe} is not built: run `make` (or CB_LCM_HUB=java for LCM's hub)")
    return [exe, str(port)]


def free_port() -> int:
    """A currently free TCP port on 127.0.0.1."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _port_open(port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=0.2):
            return True
    except OSError:
        return False


def _die_with_parent():
    # PR_SET_PDEATHSIG = 1: SIGTERM this child when the starting thread exits
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)
    except OSError:
        pass


def _kill_group(proc_or_pgid, first_sig, timeout=5.0):
    pgid = proc_or_pgid if isinstance(proc_or_pgid, int) else proc_or_pgid.pid
    try:
        os.killpg(pgid, first_sig)
    except ProcessLookupError:
        return
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if isinstance(proc_or_pgid, subprocess.Popen):
            if proc_or_pgid.poll() is not None:
                break
        else:
            try:
                os.killpg(pgid, 0)
            except ProcessLookupError:
                break
        time.sleep(0.05)
    else:
        try:
            os.killpg(pgid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    # the group may hold other members (java forks none, but be thorough)
    try:
        os.killpg(pgid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    if isinstance(proc_or_pgid, subprocess.Popen):
        proc_or_pgid.wait(timeout=5)


class Hub:
    """The LCM TCP hub on 127.0.0.1:port (port None = a free one); hub_command() says which."""

    def __init__(self, port: Optional[int] = None, out_path: Optional[str] = None,
                 tie_to_parent: bool = True):
        self.port = port or free_port()
        self.url = f"tcpq://127.0.0.1:{self.port}"
        self.out_path = out_path
        self.tie = tie_to_parent
        self.proc: Optional[subprocess.Popen] = None

    def start(self, timeout: float = 20.0) -> "Hub":
        if _port_open(self.port):
            raise RuntimeError(f"port {self.port} already in use on 127.0.0.1")
        out = open(self.out_path, "wb") if self.out_path else subprocess.DEVNULL
        self.proc = subprocess.Popen(
            hub_command(self.port),
            stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
            start_new_session=True, preexec_fn=_die_with_parent if self.tie else None)
        if out is not subprocess.DEVNULL:
            out.close()
        atexit.register(self.stop)
        deadline = time.monotonic() + timeout
        while not _port_open(self.port):
            if self.proc.poll() is not None:
                raise RuntimeError(f"LCM hub exited with {self.proc.returncode}")
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"LCM hub did not open port {self.port} in {timeout} s")
            time.sleep(0.05)
        return self

    def pause(self):
        """SIGSTOP the hub (a hub that stops reading: clients' sends block)."""
        os.kill(self.proc.pid, signal.SIGSTOP)

    def resume(self):
        os.kill(self.proc.pid, signal.SIGCONT)

    def stop(self):
        if self.proc and self.proc.poll() is None:
            try:
                os.kill(self.proc.pid, signal.SIGCONT)
            except ProcessLookupError:
                pass
            _kill_group(self.proc, signal.SIGTERM)
        self.proc = None

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()


class Logger:
    """lcm-logger (liblcm-bin) recording every channel of `url` into `path`."""

    def __init__(self, url: str, path: str, out_path: Optional[str] = None,
                 tie_to_parent: bool = True):
        self.url, self.path, self.out_path, self.tie = url, path, out_path, tie_to_parent
        self.proc: Optional[subprocess.Popen] = None

    def start(self, timeout: float = 20.0) -> "Logger":
        out = open(self.out_path, "wb") if self.out_path else subprocess.DEVNULL
        self.proc = subprocess.Popen(
            [LCM_LOGGER, "-q", "-f", f"--lcm-url={self.url}", "--flush-interval=50", self.path],
            stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
            start_new_session=True, preexec_fn=_die_with_parent if self.tie else None)
        if out is not subprocess.DEVNULL:
            out.close()
        atexit.register(self.stop)
        wait_recording(self.url, self.path, timeout, self.proc)
        return self

    def stop(self):
        if self.proc and self.proc.poll() is None:
            _kill_group(self.proc, signal.SIGINT)  # lcm-logger closes the file on SIGINT
        self.proc = None

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()


def wait_recording(url: str, path: str, timeout: float, proc=None):
    """Publish probe messages on PROBE_CHANNEL until the log file has grown: the logger is
    then subscribed and everything published afterwards is recorded."""
    import lcm
    lc = lcm.LCM(url)
    deadline = time.monotonic() + timeout
    while True:
        lc.publish(PROBE_CHANNEL, b"probe")
        time.sleep(0.1)
        if os.path.exists(path) and os.path.getsize(path) > 0:
            return
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"lcm-logger exited with {proc.returncode}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"lcm-logger on {url} wrote nothing to {path} in {timeout} s")


LOG_SYNC = 0xEDA1DA01  # lcm eventlog: every event starts with this big-endian word


class EventCounter:
    """Counts the events of an lcm-logger file as it grows, from where it last stopped: the
    header of each event (sync, event number, timestamp, channel and data lengths) gives the
    next one; a partly written event at the end is read again next time."""

    def __init__(self, path: str, skip_channels=(PROBE_CHANNEL,)):
        self.path, self.skip = path, {c.encode() for c in skip_channels}
        self.offset, self.n, self.skipped = 0, 0, 0

    def update(self) -> int:
        import struct
        try:
            with open(self.path, "rb") as f:
                f.seek(self.offset)
                buf = f.read()
        except FileNotFoundError:
            return self.n
        i = 0
        while len(buf) - i >= 28:
            sync, _, _, clen, dlen = struct.unpack_from(">IqqII", buf, i)
            if sync != LOG_SYNC:
                raise RuntimeError(f"{self.path}: no event at byte {self.offset + i}")
            end = i + 28 + clen + dlen
            if end > len(buf):
                break
            if buf[i + 28:i + 28 + clen] in self.skip:
                self.skipped += 1
            else:
                self.n += 1
            i = end
        self.offset += i
        return self.n


def wait_logged(path: str, expected: int, timeout: float, proc=None, url: Optional[str] = None):
    """Wait until the log at `path` holds at least `expected` events (probes not counted): the
    end of a run hands over on a count, not on a sleep, because on a loaded machine the hub and
    the logger can be seconds behind the publishers. With `url`, a probe is published every
    0.1 s meanwhile: lcm-logger flushes its file only when it writes an event, so without new
    traffic the last events of a run stay in its buffer until it is stopped.
    Returns (events logged, seconds waited)."""
    t0 = time.monotonic()
    c = EventCounter(path)
    lc = None
    if url is not None:
        import lcm
        lc = lcm.LCM(url)
    t_probe = 0.0
    while c.update() < expected:
        if proc is not None and proc.poll() is not None:
            c.update()
            break
        now = time.monotonic()
        if now - t0 > timeout:
            break
        if lc is not None and now - t_probe >= 0.1:
            lc.publish(PROBE_CHANNEL, b"probe")
            t_probe = now
        time.sleep(0.02)
    return c.n, time.monotonic() - t0


def _write_pid(d, name, pid):
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name + ".pid"), "w") as f:
        f.write(f"{pid}\n")


def _stop_pidfile(d, name, sig):
    p = os.path.join(d, name + ".pid")
    if not os.path.exists(p):
        print(f"cbhub: no {p}", file=sys.stderr)
        return 1
    pgid = int(open(p).read())
    try:
        os.killpg(pgid, signal.SIGCONT)
    except ProcessLookupError:
        pass
    _kill_group(pgid, sig)
    os.remove(p)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="CB LCM hub / logger helper")
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("hub-start")
    a.add_argument("--port", type=int, default=7700)
    a.add_argument("--dir", required=True)
    a = sub.add_parser("hub-stop")
    a.add_argument("--dir", required=True)
    a = sub.add_parser("log-start")
    a.add_argument("--url", default=os.environ.get("LCM_DEFAULT_URL") or "tcpq://127.0.0.1:7700")
    a.add_argument("--out", required=True)
    a.add_argument("--dir", required=True)
    a = sub.add_parser("log-stop")
    a.add_argument("--dir", required=True)
    a = ap.parse_args(argv)
    if a.cmd == "hub-start":
        os.makedirs(a.dir, exist_ok=True)
        h = Hub(a.port, os.path.join(a.dir, "hub.out"), tie_to_parent=False).start()
        _write_pid(a.dir, "hub", h.proc.pid)
        atexit.unregister(h.stop)
        print(h.url)
        return 0
    if a.cmd == "log-start":
        os.makedirs(a.dir, exist_ok=True)
        lg = Logger(a.url, a.out, os.path.join(a.dir, "logger.out"), tie_to_parent=False)
        try:
            lg.start()
        finally:
            if lg.proc:
                _write_pid(a.dir, "logger", lg.proc.pid)
            atexit.unregister(lg.stop)
        print(a.out)
        return 0
    if a.cmd == "hub-stop":
        return _stop_pidfile(a.dir, "hub", signal.SIGTERM)
    if a.cmd == "log-stop":
        return _stop_pidfile(a.dir, "logger", signal.SIGINT)
    return 2


if __name__ == "__main__":
    sys.exit(main())
