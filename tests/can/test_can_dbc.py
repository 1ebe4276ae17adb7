"""proto/cb.dbc against the C codec, with cantools as the independent decoder/encoder.

Every frame type (5 command frames, 34 state frames) goes both ways: encoded in C and decoded by
cantools, encoded by cantools and decoded in C. Tolerances are the wire quantisation. The E2E
header (AUTOSAR Profile 5) is checked and written by cantools' own Profile 5 implementation
(cantools.autosar.end_to_end), with the data ID taken from the DBC's CbE2EDataId."""
import os
import subprocess
import sys

import cantools
import numpy as np
from cantools.autosar import end_to_end as e2e
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
from cbtools.can import cb_can_layout as L
from cbtools.can import gen_dbc

DBC = os.path.join(ROOT, "proto", "cb.dbc")
VEC = os.path.join(ROOT, "build", os.environ.get("VARIANT", "rel"), "bin", "can_codec_vectors")
NAMES = L.joint_names()
SCALE = {"TauDes": 0.05, "QDes": 1e-4, "DqDes": 1e-3, "Q": 1e-6, "Dq": 1e-3, "Tau": 0.05,
         "RodForce": 1.0}


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(DBC, strict=True)


def test_dbc_is_generated_and_up_to_date():
    with open(DBC) as f:
        assert f.read() == gen_dbc.generate(), "proto/cb.dbc is stale: run tools/can/gen_dbc.py"


def test_cantools_dump_works():
    out = subprocess.run([sys.executable, "-m", "cantools", "dump", DBC], capture_output=True,
                         text=True, check=True).stdout
    for b, bus in enumerate(L.BUSES):
        assert "CMD_%s" % bus.upper() in out
    for n in NAMES:
        assert "STATE_%s" % n in out


def test_dbc_frames_match_c_layout(db):
    assert len(db.messages) == len(L.BUSES) + 34
    for b in range(len(L.BUSES)):
        m = db.get_message_by_frame_id(0x100 + b)
        assert m.is_fd and m.length == 48 and m.cycle_time == 1
        assert len(m.signals) == 2 + 4 * len(L.BUS_JOINTS[b])
        assert m.dbc.attributes["CbE2EDataId"].value == 0x100 + b
    for j in range(34):
        m = db.get_message_by_frame_id(0x200 + j)
        assert m.is_fd and m.length == 16 and m.name == "STATE_" + NAMES[j]
        assert m.dbc.attributes["CbE2EDataId"].value == 0x200 + j
        assert m.senders == ["JB_" + NAMES[j]]
        units = {s.name: s.unit for s in m.signals}
        assert units["Q"] == "rad" and units["Tau"] == "N.m" and units["RodForce"] == "N"


def _cmd_fields(tok):
    seq = int(tok[3])
    slots = [(int(tok[4 + 4 * k]), float(tok[5 + 4 * k]), float(tok[6 + 4 * k]),
              float(tok[7 + 4 * k])) for k in range(7)]
    return seq, slots


def _state_fields(tok):
    return (int(tok[3]), int(tok[4]), int(tok[5]), float(tok[6]), float(tok[7]), float(tok[8]),
            float(tok[9]))


def _near(a, b, tol):
    assert abs(a - b) <= tol, (a, b, tol)


def test_c_encode_cantools_decode(db):
    out = subprocess.run([VEC, "encode", "30"], capture_output=True, text=True,
                         check=True).stdout.splitlines()
    seen = set()
    for line in out:
        tok = line.split()
        data = bytes.fromhex(tok[2])
        if tok[0] == "C":
            b = int(tok[1])
            fid = 0x100 + b
            assert e2e.check_profile5_crc(data, _data_id(db, fid)) is True
            dec = db.decode_message(fid, data, decode_choices=False)
            seq, slots = _cmd_fields(tok)
            assert dec["Seq"] == seq
            for k, j in enumerate(L.BUS_JOINTS[b]):
                mode, tau, q, dq = slots[k]
                n = NAMES[j]
                assert dec[n + "_Mode"] == mode
                _near(dec[n + "_TauDes"], tau, 0.025 + 1e-4)
                _near(dec[n + "_QDes"], q, 0.5e-4 + 1e-6)
                _near(dec[n + "_DqDes"], dq, 0.5e-3 + 1e-5)
        else:
            j = int(tok[1])
            fid = 0x200 + j
            assert e2e.check_profile5_crc(data, _data_id(db, fid)) is True
            dec = db.decode_message(fid, data, decode_choices=False)
            seq, mode, faults, q, dq, tau, force = _state_fields(tok)
            assert dec["Seq"] == seq and dec["Mode"] == mode
            for i, fb in enumerate(L.FAULT_BITS):
                assert dec[fb] == (faults >> i) & 1
            _near(dec["Q"], q, 0.5e-6 + 1e-6)
            _near(dec["Dq"], dq, 0.5e-3 + 1e-5)
            _near(dec["Tau"], tau, 0.025 + 1e-4)
            _near(dec["RodForce"], force, 0.5 + 4e-3)
        seen.add(fid)
    assert len(seen) == 39  # every frame type


def _data_id(db, fid):
    return db.get_message_by_frame_id(fid).dbc.attributes["CbE2EDataId"].value


def _random_signals(msg, rng):
    vals = {}
    for s in msg.signals:
        if s.choices:
            vals[s.name] = int(rng.integers(0, 5))
        elif s.length == 1 or s.name == "Seq":
            vals[s.name] = int(rng.integers(0, 2 ** s.length))
        else:
            vals[s.name] = float(rng.uniform(s.minimum, s.maximum))
    return vals


def test_cantools_encode_c_decode(db):
    rng = np.random.default_rng(7)
    lines, expect = [], []
    for _ in range(10):
        for m in db.messages:
            vals = _random_signals(m, rng)
            data = m.encode(vals, strict=True, padding=False)
            data = bytes(e2e.apply_profile5_crc(data, _data_id(db, m.frame_id)))
            lines.append("%x %s" % (m.frame_id, data.hex()))
            expect.append((m, vals))
    out = subprocess.run([VEC, "decode"], input="\n".join(lines) + "\n", capture_output=True,
                         text=True, check=True).stdout.splitlines()
    assert len(out) == len(expect)
    for line, (m, vals) in zip(out, expect):
        tok = line.split()
        assert tok[0] in "CS", line
        if tok[0] == "C":
            b = m.frame_id - 0x100
            assert int(tok[1]) == b
            seq, slots = _cmd_fields(tok)
            assert seq == vals["Seq"]
            for k in range(7):
                if k >= len(L.BUS_JOINTS[b]):
                    assert slots[k] == (0, 0.0, 0.0, 0.0)  # unused slot
                    continue
                n = NAMES[L.BUS_JOINTS[b][k]]
                mode, tau, q, dq = slots[k]
                assert mode == vals[n + "_Mode"]
                _near(tau, vals[n + "_TauDes"], 0.025 + 1e-4)
                _near(q, vals[n + "_QDes"], 0.5e-4 + 1e-6)
                _near(dq, vals[n + "_DqDes"], 0.5e-3 + 1e-5)
        else:
            assert int(tok[1]) == m.frame_id - 0x200
            seq, mode, faults, q, dq, tau, force = _state_fields(tok)
            assert seq == vals["Seq"] and mode == vals["Mode"]
            assert faults == sum(vals[fb] << i for i, fb in enumerate(L.FAULT_BITS))
            _near(q, vals["Q"], 0.5e-6 + 1e-6)
            _near(dq, vals["Dq"], 0.5e-3 + 1e-5)
            _near(tau, vals["Tau"], 0.025 + 1e-4)
            _near(force, vals["RodForce"], 0.5 + 4e-3)


def test_c_rejects_what_the_dbc_forbids(db):
    """Mode values outside the DBC's [0|4] and the raw NaN marker are refused by the C decoder
    (frames sealed by cantools' Profile 5); the same frames unsealed fail the CRC."""
    m = db.get_message_by_name("STATE_R_KNEE")
    did = _data_id(db, m.frame_id)
    data = bytearray(m.encode({s.name: 0 for s in m.signals}))
    bad_mode = bytearray(data)
    bad_mode[3] = 0x05
    nan_tau = bytearray(data)
    nan_tau[10:12] = (0x8000).to_bytes(2, "little")
    frames = [e2e.apply_profile5_crc(bytes(bad_mode), did), e2e.apply_profile5_crc(bytes(nan_tau),
                                                                                 did), nan_tau]
    lines = "".join("%x %s\n" % (m.frame_id, bytes(d).hex()) for d in frames)
    out = subprocess.run([VEC, "decode"], input=lines, capture_output=True, text=True,
                         check=True).stdout.split("\n")
    assert out[0] == "REJ RANGE" and out[1] == "REJ NAN" and out[2] == "REJ CRC"
