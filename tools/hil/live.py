"""LCM helpers shared by the live tools (push.py, cmd.py, view.py): connect to the run's hub,
wait for a message on a channel, with readable errors when nothing is running."""
import os
import select
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))

DEFAULT_URL = "tcpq://127.0.0.1:7700"


class LiveError(RuntimeError):
    pass


def url_of(url=None):
    return url or os.environ.get("LCM_DEFAULT_URL") or DEFAULT_URL


def connect(url=None):
    import lcm
    u = url_of(url)
    try:
        lc = lcm.LCM(u)
    except Exception as e:  # noqa: BLE001 - liblcm says only "LCM init failed"
        raise LiveError(f"cannot connect to LCM {u} ({e}): is a HIL run going? "
                        "(`make hil run REALTIME=1` or `make hil run SCENARIO=interactive`)")
    if lc.fileno() < 0:
        raise LiveError(f"no LCM hub at {u}: start a run first (`make hil run "
                        "SCENARIO=interactive`) or give its URL with --url / LCM_DEFAULT_URL")
    return lc


def handle_for(lc, seconds):
    """Handle messages for at most `seconds` (returns early never; callers loop)."""
    deadline = time.monotonic() + seconds
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return
        r, _, _ = select.select([lc.fileno()], [], [], left)
        if r:
            lc.handle()


def wait_for(lc, channel, decode, pred=lambda m: True, timeout=3.0):
    """First message on channel (decoded) for which pred(msg) holds, or None on timeout."""
    got = []

    def on(ch, data):
        if got:
            return
        try:
            m = decode(data)
        except Exception:  # noqa: BLE001 - not our type: ignore
            return
        if pred(m):
            got.append(m)
    sub = lc.subscribe(channel, on)
    try:
        deadline = time.monotonic() + timeout
        while not got:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            r, _, _ = select.select([lc.fileno()], [], [], left)
            if r:
                lc.handle()
        return got[0]
    finally:
        lc.unsubscribe(sub)
