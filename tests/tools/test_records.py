"""The one wbc.rec reader (tools/hil/records.py, issue 23 item 7) on synthetic records encoded
by LCM's own Python encoder: complete records come back field for field, a cut last record is
not a record, a foreign payload is an error when strict and skipped otherwise, and every user
(metrics, rec_diff, replay, fault_report) sees the same records."""
import numpy as np
import pytest

from cbtools.hil import fault_report, metrics, rec_diff, records, replay
from cbtools.lcm import cblog


def _msgs(n=7):
    out = []
    for k in range(n):
        m = cblog.cblcm.wbc_state()
        m.t_us, m.seq, m.mode = 1000 * k, k, 4
        m.cop_des_w = [0.01 * k, -0.02 * k, 0.0]
        out.append(m)
    return out


def _write(path, payloads):
    with open(path, "wb") as f:
        for b in payloads:
            f.write(len(b).to_bytes(4, "little") + b)


def test_complete_records_round_trip_and_a_cut_tail_is_dropped(tmp_path):
    msgs = _msgs()
    _write(tmp_path / "wbc.rec", [m.encode() for m in msgs])
    with open(tmp_path / "wbc.rec", "ab") as f:  # a record cut mid-write
        b = msgs[0].encode()
        f.write(len(b).to_bytes(4, "little") + b[:len(b) // 2])
    got = records.messages(str(tmp_path))
    assert [m.seq for m in got] == list(range(7))
    assert [list(m.cop_des_w) for m in got] == [list(m.cop_des_w) for m in msgs]
    assert records.count(str(tmp_path)) == fault_report.rec_count(str(tmp_path)) == 7
    assert len(metrics.load_recorder(str(tmp_path)).fields["seq"]) == 7
    assert np.array_equal(rec_diff.read_rec(str(tmp_path))["seq"], np.arange(7))
    assert np.allclose(replay.load_wbc_rec(str(tmp_path))["t_s"], np.arange(7) * 1e-3)


def test_a_foreign_record_is_an_error_when_strict(tmp_path):
    msgs = _msgs(3)
    _write(tmp_path / "wbc.rec", [msgs[0].encode(), b"\x00" * 16, msgs[2].encode()])
    with pytest.raises(ValueError, match="record 1 is not a known CB type"):
        records.messages(str(tmp_path))
    assert [m.seq for m in records.messages(str(tmp_path), strict=False)] == [0, 2]
    with pytest.raises(ValueError, match="record 1"):
        rec_diff.read_rec(str(tmp_path))


def test_a_missing_record_is_empty(tmp_path):
    assert records.payloads(str(tmp_path)) == [] and records.count(str(tmp_path)) == 0
    assert metrics.load_recorder(str(tmp_path)) is None
    assert replay.load_wbc_rec(str(tmp_path)) is None


def test_a_restarted_wbcs_record_follows_the_first(tmp_path):
    """Issue 21: the WBC that replaces a dead one writes wbc.2.rec; the first one's wbc.rec may
    end in a record cut by its SIGKILL. A run's record is wbc.rec's complete records, then
    wbc.2.rec's, for every user (a directory or the wbc.rec path)."""
    msgs = _msgs(9)
    _write(tmp_path / "wbc.rec", [m.encode() for m in msgs[:4]])
    with open(tmp_path / "wbc.rec", "ab") as f:  # cut by the SIGKILL
        b = msgs[4].encode()
        f.write(len(b).to_bytes(4, "little") + b[:10])
    _write(tmp_path / "wbc.2.rec", [m.encode() for m in msgs[5:]])
    want = [0, 1, 2, 3, 5, 6, 7, 8]
    assert [m.seq for m in records.messages(str(tmp_path))] == want
    assert [m.seq for m in records.messages(str(tmp_path / "wbc.rec"))] == want
    assert records.count(str(tmp_path)) == fault_report.rec_count(str(tmp_path)) == 8
    assert list(rec_diff.read_rec(str(tmp_path))["seq"]) == want
    assert list(metrics.load_recorder(str(tmp_path)).fields["seq"]) == want
    assert records.rec_files(str(tmp_path)) == [str(tmp_path / "wbc.rec"),
                                                str(tmp_path / "wbc.2.rec")]
