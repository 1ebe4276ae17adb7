"""wbc.rec, the WBC's flight record: its one reader (issue 23 item 7, docs/architecture.md
"Record formats and their readers").

Format: a sequence of records, each a u32 little-endian payload length and the payload, an
LCM-encoded ``cblcm.wbc_state`` (fingerprint first, as on the CB_WBC channel), in lockstep
order. Written by firmware/telemetry/cb_recorder.c in cb_wbc_fw. A run killed mid-write leaves
a cut last record: it is not a record (dropped, never an error); records lost from the writer's
ring are counted by fault_report.records_lost.

A restarted WBC (issue 21: a scenario's wbc_die with restart_after_s) writes its own record
beside the first one's, wbc.2.rec (the first one's may end in a cut record): a run's record is
wbc.rec followed by wbc.2.rec, wbc.3.rec, ... in that order, each read as above.

Users: cbtools.hil.metrics.load_recorder (CB_WBC as a cblog.Channel, lenient), rec_diff.py
(strict: every record a known CB type), replay.py (strict), fault_report.py (count only).
"""
import os


def rec_path(path):
    """A wbc.rec file, or the run directory holding one."""
    return os.path.join(path, "wbc.rec") if os.path.isdir(path) else path


def rec_files(path):
    """wbc.rec and the records of restarted WBCs beside it (wbc.2.rec, ...), in run order; only
    those that exist."""
    path = rec_path(path)
    out = [path] if os.path.exists(path) else []
    if os.path.basename(path) == "wbc.rec":
        d = os.path.dirname(path)
        for k in range(2, 100):
            p = os.path.join(d, f"wbc.{k}.rec")
            if not os.path.exists(p):
                break
            out.append(p)
    return out


def _file_payloads(path):
    with open(path, "rb") as f:
        data = f.read()
    out, i = [], 0
    while i + 4 <= len(data):
        n = int.from_bytes(data[i:i + 4], "little")
        if i + 4 + n > len(data):
            break  # cut last record (run stopped mid-write)
        out.append(data[i + 4:i + 4 + n])
        i += 4 + n
    return out


def payloads(path):
    """The complete records' payloads (bytes), in run order (wbc.rec, then the restarted WBCs'
    wbc.2.rec, ...); [] if there is no record."""
    return [p for f in rec_files(path) for p in _file_payloads(f)]


def count(path):
    """Complete records in wbc.rec (0 if missing)."""
    return len(payloads(path))


def messages(path, strict=True):
    """The decoded records (cblcm types, normally all wbc_state). strict: a record that is not
    a known CB type raises ValueError naming its index; otherwise it is skipped."""
    from cbtools.lcm import cblog
    msgs = []
    for k, p in enumerate(payloads(path)):
        m = cblog.decode(p)
        if m is None:
            if strict:
                raise ValueError(f"{rec_path(path)}: record {k} is not a known CB type")
            continue
        msgs.append(m)
    return msgs
