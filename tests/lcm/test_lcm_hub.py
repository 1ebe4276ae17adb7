"""cb_lcm_hub (tools/lcm/cb_lcm_hub.c) against LCM's own hub, lcm.lcm.TCPService (liblcm-java
1.3.1), as the reference for the protocol: the same clients (python-lcm over the C tcpq
provider) receive the same messages from both. Then what it is for: a reader that stops
reading does not stall a publisher or the other readers, and malformed input closes only the
client that sent it. Every wait is bounded in count and time; loopback only."""
import os
import re
import select
import socket
import struct
import subprocess
import threading
import time

import lcm
import pytest

from cbtools.lcm import cbhub

HUB = os.path.join(cbhub.ROOT, "build", os.environ.get("VARIANT", "rel"), "bin", "cb_lcm_hub")


def _start(kind, tmp_path, extra=()):
    port = cbhub.free_port()
    argv = [HUB, *extra, str(port)] if kind == "cb" else cbhub.hub_command(port, "java")
    out = open(tmp_path / f"hub-{kind}.out", "w")
    proc = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    deadline = time.monotonic() + 20
    while not cbhub._port_open(port):
        assert proc.poll() is None, f"{kind} hub exited"
        assert time.monotonic() < deadline, f"{kind} hub did not listen"
        time.sleep(0.05)
    return proc, f"tcpq://127.0.0.1:{port}", tmp_path / f"hub-{kind}.out"


def _stop(proc):
    proc.terminate()
    proc.wait(timeout=10)


def _drain(lc, got, n, timeout=10.0):
    deadline = time.monotonic() + timeout
    while len(got) < n and time.monotonic() < deadline:
        if select.select([lc.fileno()], [], [], 0.05)[0]:
            lc.handle()
    # and anything more that arrives shortly (a message that should not have come)
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        if select.select([lc.fileno()], [], [], 0.05)[0]:
            lc.handle()


def _exchange(url):
    """What three clients receive for one fixed script of subscriptions and publications."""
    pub, a, b = lcm.LCM(url), lcm.LCM(url), lcm.LCM(url)
    got = {"pub": [], "a": [], "b": []}
    rec = lambda k: (lambda ch, d: got[k].append((ch, d)))  # noqa: E731
    a.subscribe("CB_STATE", rec("a"))          # exact: must not match CB_STATE_X (whole name)
    sb = b.subscribe("CB_.*", rec("b"))        # a regular expression
    b.subscribe("OTHER|THIRD", rec("b"))
    pub.subscribe("CB_WBC", rec("pub"))         # a publisher gets its own messages too
    time.sleep(0.3)                             # subscriptions reach the hub before publishing
    script = [("CB_STATE", b"s0"), ("CB_STATE_X", b"x0"), ("CB_WBC", b"w0"), ("OTHER", b"o0"),
              ("NOPE", b"n0"), ("THIRD", b""), ("CB_STATE", bytes(range(256)) * 40)]
    for ch, d in script:
        pub.publish(ch, d)
    want = {"a": 2, "b": 6, "pub": 1}
    for k, lc in (("a", a), ("b", b), ("pub", pub)):
        _drain(lc, got[k], want[k])
    b.unsubscribe(sb)
    time.sleep(0.3)
    pub.publish("CB_WBC", b"w1")  # b no longer subscribed to CB_.*; pub still gets it
    _drain(b, got["b"], len(got["b"]) + 1, timeout=0.5)
    _drain(pub, got["pub"], 2)
    return got


def test_same_deliveries_as_lcms_own_hub(tmp_path):
    seen = {}
    for kind in ("java", "cb"):
        proc, url, _ = _start(kind, tmp_path)
        try:
            seen[kind] = _exchange(url)
        finally:
            _stop(proc)
    assert seen["cb"] == seen["java"]
    assert [ch for ch, _ in seen["cb"]["a"]] == ["CB_STATE", "CB_STATE"]
    assert len(seen["cb"]["b"]) == 6 and len(seen["cb"]["pub"]) == 2


def _stalled_reader(url):
    """A raw tcpq client that subscribes to everything and then never reads."""
    port = int(url.rsplit(":", 1)[1])
    s = socket.create_connection(("127.0.0.1", port))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.sendall(struct.pack(">II", 0x287617FB, 0x0100))
    s.sendall(struct.pack(">II", 2, 2) + b".*")
    return s


def stalled_reader_run(kind, tmp_path, extra=(), n=10000, timeout=60.0):
    """Publish n messages of 4 kB while one subscriber never reads; the publisher keeps at
    most 100 messages (400 kB) ahead of a live reader. Returns (the live reader's sequence
    numbers, whether the publisher finished, the hub's output file)."""
    proc, url, out = _start(kind, tmp_path, extra)
    try:
        stalled = _stalled_reader(url)
        live, pub = lcm.LCM(url), lcm.LCM(url)
        got = []
        live.subscribe("CB_BULK", lambda ch, d: got.append(struct.unpack(">Q", d[:8])[0]))
        time.sleep(0.3)
        payload, done, end = b"\0" * 4000, threading.Event(), time.monotonic() + timeout

        def publish():
            for i in range(n):
                while i - len(got) > 100:
                    if time.monotonic() > end:
                        return  # the live reader gets nothing more: the hub is stalled
                    time.sleep(0.001)
                pub.publish("CB_BULK", struct.pack(">Q", i) + payload)
            done.set()
        threading.Thread(target=publish, daemon=True).start()
        while len(got) < n and time.monotonic() < end:
            if select.select([live.fileno()], [], [], 0.05)[0]:
                live.handle()
        finished = done.wait(timeout=5)
        stalled.close()
    finally:
        proc.kill() if kind == "java" else _stop(proc)
    return got, finished, out


def test_a_reader_that_stops_reading_stalls_nobody(tmp_path):
    """40 MB through the hub while one subscriber reads nothing: the publisher finishes, the
    live reader gets every message in order, and the stalled one loses what does not fit in
    its 1 MiB queue (reported at exit). LCM's hub stalls here: `python
    tests/lcm/test_lcm_hub.py java` (docs/lcm.md "The hub")."""
    n = 10000
    got, finished, out = stalled_reader_run("cb", tmp_path, ["--queue-mib", "1"], n)
    assert finished, "the publisher is blocked behind the stalled reader"
    assert got == list(range(n)), f"live reader got {len(got)} of {n}"
    text = out.read_text()
    m = re.search(r"(\d+) messages published, (\d+) deliveries dropped", text)
    assert m and int(m.group(1)) >= n
    assert int(m.group(2)) > n // 2, text  # the stalled reader's: ~1 MiB of 40 MB fits


@pytest.mark.parametrize("junk", [
    struct.pack(">II", 1, 5000) + b"x" * 16,      # channel longer than any LCM channel
    struct.pack(">II", 1, 2) + b"AB" + struct.pack(">I", 0x7FFFFFFF),  # 2 GB message
])
def test_malformed_input_closes_only_its_sender(tmp_path, junk):
    proc, url, out = _start("cb", tmp_path)
    try:
        port = int(url.rsplit(":", 1)[1])
        bad = socket.create_connection(("127.0.0.1", port))
        bad.sendall(struct.pack(">II", 0x287617FB, 0x0100) + junk)
        bad.settimeout(5)
        data = b""
        while True:  # the hub's greeting, then EOF: the hub closed it
            chunk = bad.recv(4096)
            if not chunk:
                break
            data += chunk
        assert data == struct.pack(">II", 0x287617FA, 0x0100)
        pub, sub = lcm.LCM(url), lcm.LCM(url)
        got = []
        sub.subscribe("CB_OK", lambda ch, d: got.append(d))
        time.sleep(0.3)
        pub.publish("CB_OK", b"still here")
        _drain(sub, got, 1)
        assert got == [b"still here"]
    finally:
        _stop(proc)
    assert "malformed record" in out.read_text()


def test_a_half_sent_message_is_never_relayed(tmp_path):
    proc, url, _ = _start("cb", tmp_path)
    try:
        port = int(url.rsplit(":", 1)[1])
        sub = lcm.LCM(url)
        got = []
        sub.subscribe("CB_HALF", lambda ch, d: got.append(d))
        time.sleep(0.3)
        s = socket.create_connection(("127.0.0.1", port))
        rec = struct.pack(">II", 1, 7) + b"CB_HALF" + struct.pack(">I", 100) + b"y" * 40
        s.sendall(struct.pack(">II", 0x287617FB, 0x0100) + rec)  # 60 of the 100 data bytes
        s.close()
        _drain(sub, got, 1, timeout=1.0)
        assert got == []
    finally:
        _stop(proc)


def test_bad_arguments_are_refused():
    for args in (["0"], ["70000"], ["--queue-mib", "0", "7700"], ["--bogus"]):
        r = subprocess.run([HUB, *args], capture_output=True, text=True, timeout=10)
        assert r.returncode == 2, args
        assert r.stderr.strip(), args


if __name__ == "__main__":  # the stalled-reader run on either hub: python THIS [cb|java]
    import pathlib
    import sys
    import tempfile
    kind = sys.argv[1] if len(sys.argv) > 1 else "java"
    got, finished, _ = stalled_reader_run(kind, pathlib.Path(tempfile.mkdtemp()), timeout=20.0)
    print(f"{kind} hub: the live reader got {len(got)} of 10000 messages; "
          f"publisher {'finished' if finished else 'stalled'}")
