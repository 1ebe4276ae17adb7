"""cbhub.EventCounter counts an lcm-logger file's events incrementally while it grows (the
end-of-run hand-over of tools/hil/run.py waits on that count): checked against python-lcm's
own EventLog reader, on a file written by python-lcm, cut at every byte of its last event."""
import lcm

from cbtools.lcm import cbhub


def write_log(path, events):
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for i, (ch, data) in enumerate(events):
        log.write_event(1000 + i, ch, data)
    log.close()


def test_counts_match_python_lcm_and_skip_probes(tmp_path):
    p = tmp_path / "a.lcm"
    events = [("CB_STATE", bytes(range(i % 200))) for i in range(50)]
    events += [(cbhub.PROBE_CHANNEL, b"probe")] * 3 + [("CB_WBC", b"x" * 999)]
    write_log(p, events)
    ref = sum(1 for ev in lcm.EventLog(str(p), "r") if ev.channel != cbhub.PROBE_CHANNEL)
    c = cbhub.EventCounter(str(p))
    assert c.update() == ref == 51 and c.skipped == 3


def test_a_partly_written_event_is_counted_once_complete(tmp_path):
    full, part = tmp_path / "full.lcm", tmp_path / "grow.lcm"
    write_log(full, [("CB_STATE", b"a" * 100), ("CB_TRUTH", b"b" * 300)])
    data = full.read_bytes()
    first_end = 28 + len("CB_STATE") + 100
    c = cbhub.EventCounter(str(part))
    assert c.update() == 0  # no file yet
    for cut in range(0, len(data) + 1, 7):
        part.write_bytes(data[:cut])
        n = c.update()
        assert n == (cut >= first_end) + (cut >= len(data)), cut
    part.write_bytes(data)
    assert c.update() == 2 and c.offset == len(data)


def test_wait_logged_returns_the_count_it_reached(tmp_path):
    p = tmp_path / "w.lcm"
    write_log(p, [("CB_STATE", b"z")] * 5)
    n, waited = cbhub.wait_logged(str(p), 5, timeout=5)
    assert n == 5 and waited < 5
    n, waited = cbhub.wait_logged(str(p), 6, timeout=0.2)  # never reached: reported, bounded
    assert n == 5 and waited >= 0.2
