"""tools/hil/rec_diff.py on small synthetic flight records (wbc.rec format: u32 length +
LCM-encoded cblcm.wbc_state): identical records give no difference; a record with one
field perturbed at one cycle is reported as exactly that field, that cycle and that size."""
import os
import subprocess
import sys

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))

from cbtools.lcm import cblog
from cbtools.hil import rec_diff

N = 25


def make_msgs(seed=3):
    rng = np.random.default_rng(seed)
    msgs = []
    for k in range(N):
        m = cblog.cblcm.wbc_state()
        m.t_us = 1000 * k
        m.seq = k
        m.mode = 4
        m.flags = int(rng.integers(0, 8))
        m.com_w = list(rng.normal(size=3))
        m.dcom_w = list(rng.normal(size=3))
        m.cop_des_w = list(rng.normal(size=3))
        m.f_S_des_N = [list(rng.normal(size=3) * 100) for _ in range(8)]
        m.contact_active = [1] * 8
        m.tau_cmd_Nm = list(rng.normal(size=34) * 10)
        msgs.append(m)
    return msgs


def write_rec(path, msgs):
    with open(path, "wb") as f:
        for m in msgs:
            b = m.encode()
            f.write(len(b).to_bytes(4, "little") + b)


def test_identical_records_have_no_difference(tmp_path):
    write_rec(tmp_path / "a.rec", make_msgs())
    write_rec(tmp_path / "b.rec", make_msgs())
    rows, na, nb = rec_diff.diff(rec_diff.read_rec(str(tmp_path / "a.rec")),
                                 rec_diff.read_rec(str(tmp_path / "b.rec")))
    assert na == nb == N
    assert len(rows) > 10  # every numeric field compared
    assert all(r["first_cycle"] is None and r["max_abs"] == 0.0 for r in rows)
    r = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "hil", "rec_diff.py"),
                        str(tmp_path / "a.rec"), str(tmp_path / "b.rec")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "identical" in r.stdout


def test_one_perturbed_field_is_reported_alone(tmp_path):
    a, b = make_msgs(), make_msgs()
    b[17].tau_cmd_Nm[5] += 2.5e-9  # one element, one cycle
    b[20].tau_cmd_Nm[30] -= 1e-12
    write_rec(tmp_path / "a.rec", a)
    write_rec(tmp_path / "b.rec", b)
    rows, _, _ = rec_diff.diff(rec_diff.read_rec(str(tmp_path / "a.rec")),
                               rec_diff.read_rec(str(tmp_path / "b.rec")))
    differing = [r for r in rows if r["first_cycle"] is not None]
    assert [r["field"] for r in differing] == ["tau_cmd_Nm"]
    d = differing[0]
    assert d["first_cycle"] == 17 and d["first_t_us"] == 17000 and d["n_cycles"] == 2
    assert abs(d["max_abs"] - 2.5e-9) < 1e-15
    r = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "hil", "rec_diff.py"),
                        str(tmp_path / "a.rec"), str(tmp_path / "b.rec"), "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 1
    lines = [ln for ln in r.stdout.splitlines() if ln.split() and ln.split()[0] in
             rec_diff.read_rec(str(tmp_path / "a.rec"))]
    assert [ln.split()[0] for ln in lines] == ["tau_cmd_Nm"]
    # the same field left out with --ignore: identical again
    r = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "hil", "rec_diff.py"),
                        str(tmp_path / "a.rec"), str(tmp_path / "b.rec"), "--ignore",
                        "tau_cmd_Nm"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout


def test_length_mismatch_and_bad_input(tmp_path):
    msgs = make_msgs()
    write_rec(tmp_path / "a.rec", msgs)
    write_rec(tmp_path / "b.rec", msgs[:-3])
    tool = os.path.join(ROOT, "tools", "hil", "rec_diff.py")
    r = subprocess.run([sys.executable, tool, str(tmp_path / "a.rec"), str(tmp_path / "b.rec")],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "lengths differ" in r.stdout
    (tmp_path / "junk.rec").write_bytes(b"\x05\x00\x00\x00hello")
    r = subprocess.run([sys.executable, tool, str(tmp_path / "a.rec"), str(tmp_path / "junk.rec")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "not a known CB type" in r.stderr
