"""CAN traces over the userspace bus: stand-in WBC and boards (real codec, validator, port
layer) exchange 1 kHz traffic on 5 vbus buses in lockstep, cb_vbus_dump records one candump -l
log per bus; python-can reads it, cantools decodes it (library and CLI), the checker verifies
periods, counts and values, the bus load is below 50 %, and two runs give identical traces.
Bit counts are checked against the classic-CAN worst-case formula of Davis et al. (2007)."""
import json
import os
import random
import subprocess
import sys
import time

import can
import cantools
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
from cbtools.can import cb_can_layout as L
from cbtools.can import cbtrace

BIN = os.path.join(ROOT, "build", os.environ.get("VARIANT", "rel"), "bin")
DBC = os.path.join(ROOT, "proto", "cb.dbc")
CYCLES = 400


# ---- bit counting -----------------------------------------------------------------------------
def test_classic_worst_case_matches_davis_2007():
    # 11-bit ID, s data bytes: 55 + 10 s bits with worst-case stuffing (Davis et al. 2007, eq. 1)
    for s in range(9):
        m = can.Message(arbitration_id=0x123, data=bytes(s), is_extended_id=False)
        assert cbtrace.frame_bits(m) == (55 + 10 * s, 0)
    # 29-bit ID: 80 + 10 s (same paper)
    for s in range(9):
        m = can.Message(arbitration_id=0x1234567, data=bytes(s), is_extended_id=True)
        assert cbtrace.frame_bits(m)[0] == 80 + 10 * s


def test_crc15_check_value():
    bits = [b for byte in b"123456789" for b in cbtrace._bits(byte, 8)]
    assert cbtrace._crc15(bits) == 0x059E  # CRC-15/CAN check value


def _stuff(bits):
    pos = set(cbtrace._stuff_positions(bits))
    out = []
    for i, b in enumerate(bits):
        out.append(b)
        if i in pos:
            out.append(1 - b)
    return out


def _destuff(stream):
    out, run, last, skip = [], 0, None, False
    for b in stream:
        if skip:
            assert b != last, "stuff bit must be the complement"
            skip, run, last = False, 1, b
            continue
        out.append(b)
        run = run + 1 if b == last else 1
        last = b
        if run == 5:
            skip = True
    return out


def test_exact_stuffing_is_a_valid_stuffing_and_below_worst_case():
    rnd = random.Random(3)
    for _ in range(300):
        bits = [rnd.choice([0, 0, 0, 1]) for _ in range(rnd.randint(1, 600))]
        stream = _stuff(bits)
        assert all(len(set(stream[i:i + 6])) == 2 for i in range(len(stream) - 5))
        assert _destuff(stream) == bits
        assert len(stream) - len(bits) <= (len(bits) - 1) // 4
    for _ in range(200):
        n = rnd.choice(cbtrace.FD_DLC_LENS)
        m = can.Message(arbitration_id=rnd.randrange(0x800), is_extended_id=False, is_fd=True,
                        bitrate_switch=True, data=bytes(rnd.randrange(256) for _ in range(n)))
        e, w = cbtrace.frame_bits(m, exact=True), cbtrace.frame_bits(m)
        assert e[0] <= w[0] and e[1] <= w[1]


def test_budget_every_bus_below_half():
    for bus, (frames, us, load) in cbtrace.budget().items():
        assert load < 0.5, (bus, load)
    # 48-byte FD frame, worst case: 34 nominal bits + 518 data bits
    m = can.Message(arbitration_id=0x100, data=bytes(48), is_fd=True, bitrate_switch=True,
                    is_extended_id=False)
    assert cbtrace.frame_bits(m) == (34, 518)


# ---- traffic over the vbus -------------------------------------------------------------------
def _run_traffic(tmp, tag):
    buses = ["p%d%s%d" % (os.getpid() % 100000, tag, b) for b in range(5)]
    for b in buses:
        try:
            os.unlink("/dev/shm/cb_vbus_" + b)
        except FileNotFoundError:
            pass
    os.makedirs(tmp, exist_ok=True)
    ready = os.path.join(tmp, "ready")
    rec = subprocess.Popen([os.path.join(BIN, "cb_vbus_dump"), "-d", tmp, "-r", ready] + buses,
                           stderr=subprocess.PIPE, text=True)
    try:
        for _ in range(500):
            if os.path.exists(ready):
                break
            time.sleep(0.01)
        assert os.path.exists(ready)
        ifs = ",".join(buses)
        bready = os.path.join(tmp, "boards_ready")
        boards = subprocess.Popen([os.path.join(BIN, "cb_can_standin"), "-R", "boards", "-i", ifs,
                                   "-c", str(CYCLES), "-r", bready], stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True)
        # the WBC starts once the boards have every bus open (a fixed 0.1 s raced the boards'
        # start at load 17: cycle 0 went unanswered and the traces differed, session 7)
        for _ in range(3000):
            if os.path.exists(bready) or boards.poll() is not None:
                break
            time.sleep(0.01)
        assert os.path.exists(bready), "the boards stand-in did not open its buses in 30 s"
        wbc = subprocess.run([os.path.join(BIN, "cb_can_standin"), "-R", "wbc", "-i", ifs, "-c",
                              str(CYCLES), "-x"], capture_output=True, text=True, timeout=60)
        bout, berr = boards.communicate(timeout=60)
    finally:
        time.sleep(0.05)
        rec.terminate()
        _, rerr = rec.communicate(timeout=10)
        for b in buses:
            try:
                os.unlink("/dev/shm/cb_vbus_" + b)
            except FileNotFoundError:
                pass
    logs = [os.path.join(tmp, b + ".log") for b in buses]
    return {"wbc": wbc, "wbc_summary": json.loads(wbc.stdout), "boards_summary": json.loads(bout),
            "boards_stderr": berr, "rec_rc": rec.returncode, "rec_stderr": rerr, "logs": logs,
            "buses": buses}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return _run_traffic(str(tmp_path_factory.mktemp("vbus_a")), "a")


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(DBC)


def test_standins_agree_and_backend_is_printed(run):
    assert run["wbc"].returncode == 0, run["wbc"].stdout + run["wbc"].stderr
    s = run["wbc_summary"]
    assert s["ok"] and s["accepted"] == CYCLES * 34 and s["mismatches"] == 0
    assert "CAN backend: vbus (userspace, /dev/shm/cb_vbus_" in run["wbc"].stderr
    assert "CAN backend: vbus (userspace" in run["boards_stderr"]
    assert run["rec_rc"] == 0, run["rec_stderr"]  # the recorder lost nothing


def test_boards_reject_exactly_the_injected_frames(run):
    b = run["boards_summary"]
    assert b["ok"] and b["accepted"] == CYCLES * 5
    assert b["buses"][0]["rejected"] == {"UNKNOWN_ID": 1, "LENGTH": 1, "DUPLICATE": 1}
    for bus in b["buses"][1:]:
        assert bus["rejected"] == {} and bus["lost"] == 0


def test_logreader_reads_every_bus(run):
    for b, path in enumerate(run["logs"]):
        msgs = cbtrace.read_log(path)
        n = 1 + len(L.BUS_JOINTS[b])
        assert len(msgs) == CYCLES * n + (3 if b == 0 else 0)
        assert all(m.channel == run["buses"][b] for m in msgs)
        cmd = [m for m in msgs if m.arbitration_id == L.cmd_id(b)]
        assert cmd[0].is_fd and cmd[0].bitrate_switch and len(cmd[0].data) == 48
        assert cmd[0].timestamp == 0.0 and cmd[1].timestamp == pytest.approx(0.001, abs=1e-9)


def test_cantools_decode_cli(run):
    with open(run["logs"][2]) as f:
        head = "".join(f.readline() for _ in range(8))
    out = subprocess.run([sys.executable, "-m", "cantools", "decode", DBC], input=head,
                         capture_output=True, text=True, check=True).stdout
    assert "CMD_TORSO_NECK(" in out and "TORSO_FLEX_TauDes:" in out and " N.m" in out
    assert "STATE_TORSO_FLEX(" in out and "RodForce:" in out


def test_trace_periods_values_and_load(run, db):
    logs = {b: cbtrace.read_log(p) for b, p in enumerate(run["logs"])}
    problems, report = cbtrace.check_traffic(logs, db, CYCLES, inject=True)
    assert problems == []
    for bus, rep in report.items():
        assert rep["cmd_period_median_us"] == pytest.approx(1000.0)
        assert rep["load"]["load_worst"] < 0.5 and rep["load"]["load_exact"] < 0.5
        assert rep["load"]["load_exact"] <= rep["load"]["load_worst"]


def test_checker_detects_a_tampered_state(run, db, tmp_path):
    src = run["logs"][1]
    lines = open(src).read().splitlines()
    i = next(k for k, ln in enumerate(lines) if " 20A##" in ln and k > 100)  # l_knee state
    head, data = lines[i].split("##")
    raw = bytearray.fromhex(data[1:])
    raw[10] ^= 0x01  # tau LSB
    lines[i] = head + "##" + data[0] + raw.hex().upper()
    bad = tmp_path / "bad.log"
    bad.write_text("\n".join(lines) + "\n")
    logs = {1: cbtrace.read_log(str(bad))}
    problems, _ = cbtrace.check_traffic(logs, db, CYCLES)
    assert any("L_KNEE: 1 state frames inconsistent" in p for p in problems), problems
    assert any("1 frames with a bad E2E CRC (first ID 0x20A)" in p for p in problems), problems


def test_two_runs_give_identical_traces(run, tmp_path):
    again = _run_traffic(str(tmp_path / "b"), "b")
    # the second run complete, as the first (so a difference below is one of content)
    assert again["wbc"].returncode == 0, again["wbc"].stderr
    assert again["wbc_summary"]["ok"] and again["boards_summary"]["ok"], (
        again["wbc_summary"], again["boards_summary"], again["boards_stderr"])
    for a, b, na, nb in zip(run["logs"], again["logs"], run["buses"], again["buses"]):
        ta = open(a).read().replace(" %s " % na, " X ")
        tb = open(b).read().replace(" %s " % nb, " X ")
        assert ta == tb


def test_busload_cli(run):
    out = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "can", "busload.py"),
                          "--json"] + run["logs"], capture_output=True, text=True, check=True)
    loads = json.loads(out.stdout)
    assert set(loads) == set(run["buses"])
    assert all(0.3 < v["load_worst"] < 0.5 for v in loads.values())
