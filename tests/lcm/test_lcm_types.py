"""Every CB LCM type: Python (lcm-gen 1.5.3) encode/decode round trip with random content,
fingerprint and size against an independent reading of the .lcm file, C (Debian lcm-gen 1.3.1)
decode/re-encode of the Python bytes, and the literal array sizes against cb_model.h."""
import math
import os
import random
import re
import struct
import subprocess

import pytest

HERE = os.path.dirname(__file__)
from cbtools.lcm import cblog
import lcm_parse  # noqa: E402

ROOT = lcm_parse.ROOT
ECHO = os.path.join(ROOT, "build", "rel", "bin", "cb_lcm_echo")
SPEC = lcm_parse.all_types()
NAMES = sorted(SPEC)


def _rand_scalar(rng, t):
    if t == "int8_t":
        return rng.randint(-128, 127)
    if t == "int16_t":
        return rng.randint(-32768, 32767)
    if t == "int32_t":
        return rng.randint(-2**31, 2**31 - 1)
    if t == "int64_t":
        return rng.randint(-2**63, 2**63 - 1)
    if t == "float":  # exactly representable in float32
        return struct.unpack("f", struct.pack("f", rng.uniform(-1e6, 1e6)))[0]
    if t == "double":
        r = rng.random()
        if r < 0.05:
            return float("nan")
        if r < 0.08:
            return float("inf") if rng.random() < 0.5 else -float("inf")
        return rng.uniform(-1e9, 1e9) * 10 ** rng.randint(-12, 0)
    if t == "boolean":
        return rng.random() < 0.5
    raise AssertionError(t)


def _rand_value(rng, t, dims):
    if t == "byte":
        n = int(dims[0])
        return bytes(rng.randrange(256) for _ in range(n))
    if not dims:
        return _rand_scalar(rng, t)
    return [_rand_value(rng, t, dims[1:]) for _ in range(int(dims[0]))]


def _same(a, b):
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b and type(a) is type(b) or (isinstance(a, (bytes, bytearray)) and bytes(a) == bytes(b))


def _random_msg(name, seed):
    rng = random.Random(seed)
    msg = cblog.TYPES[name]()
    for t, n, dims in SPEC[name]:
        setattr(msg, n, _rand_value(rng, t, dims))
    return msg


def test_every_lcm_file_has_a_generated_type_and_a_channel():
    assert set(NAMES) == set(cblog.TYPES)
    assert set(cblog.CHANNELS.values()) == set(cblog.TYPES.values())


@pytest.mark.parametrize("name", NAMES)
def test_every_type_has_t_us_first(name):
    assert SPEC[name][0][:2] == ("int64_t", "t_us")


@pytest.mark.parametrize("name", NAMES)
def test_fixed_size_arrays_only(name):
    for t, n, dims in SPEC[name]:
        assert t != "string", f"{name}.{n}: strings allocate in lcm-gen C"
        assert all(d.isdigit() for d in dims), f"{name}.{n}: variable-length array"


@pytest.mark.parametrize("name", NAMES)
def test_python_round_trip(name):
    cls = cblog.TYPES[name]
    for seed in range(5):
        msg = _random_msg(name, seed)
        data = msg.encode()
        assert len(data) == lcm_parse.encoded_size(SPEC[name])
        back = cls.decode(data)
        for t, n, dims in SPEC[name]:
            assert _same(getattr(msg, n), getattr(back, n)), f"{name}.{n} seed {seed}"
        assert back.encode() == data
        assert cblog.decode(data).__class__ is cls


@pytest.mark.parametrize("name", NAMES)
def test_fingerprint_matches_independent_hash(name):
    want = lcm_parse.fingerprint(SPEC[name])
    assert cblog.TYPES[name]._get_hash_recursive([]) == want
    out = subprocess.run([ECHO, "--hash", name], check=True, capture_output=True, text=True)
    assert int(out.stdout, 16) == want
    out = subprocess.run([ECHO, "--size", name], check=True, capture_output=True, text=True)
    assert int(out.stdout) == lcm_parse.encoded_size(SPEC[name])


@pytest.mark.parametrize("name", NAMES)
def test_c_decodes_and_reencodes_python_bytes(name):
    for seed in range(3):
        data = _random_msg(name, 100 + seed).encode()
        out = subprocess.run([ECHO, name], input=data, check=True, capture_output=True)
        assert out.stdout == data, f"C re-encoding of {name} differs (seed {seed})"


def test_c_rejects_foreign_fingerprint():
    data = _random_msg("push", 7).encode()
    r = subprocess.run([ECHO, "robot_state"], input=data, capture_output=True)
    assert r.returncode != 0


def _header_defines():
    text = open(os.path.join(ROOT, "build", "gen", "cb_model.h")).read()
    text += open(os.path.join(ROOT, "firmware", "common", "cb_config.h")).read()
    return {k: int(v) for k, v in re.findall(r"#define\s+(CB_\w+)\s+(\d+)\s*$", text, re.M)}


# Which model constant each literal array size stands for (LCM needs literals). A new array
# field must be classified here, so a changed CB_N_JOINTS cannot silently drift.
_JOINT_FIELDS = {"q_rad", "dq_rad_s", "tau_meas_Nm", "tau_cmd_Nm", "tau_des_Nm", "state",
                 "fault_flags", "valve_current_A", "p_a_Pa", "p_b_Pa", "rx_frames",
                 "bad_frames", "age_us", "damping_Nm_s_rad"}
_CONTACT_FIELDS = {"f_S_des_N", "contact_active", "contact_pos_w", "contact_force_N"}
_TASK_FIELDS = {"task_link", "task_pos_w", "task_kp_N_m", "task_kd_N_s_m", "task_force_N",
                "task_active", "task_des_w"}
_SOLE_FIELDS = {"sole_contact", "sole_force_N", "sole_cop_w"}


def test_literal_sizes_match_model_header():
    d = _header_defines()
    seen = set()
    for name, members in SPEC.items():
        for t, n, dims in members:
            if not dims:
                continue
            first = int(dims[0])
            if n in _JOINT_FIELDS:
                assert first == d["CB_N_JOINTS"], f"{name}.{n}"
            elif n in _CONTACT_FIELDS:
                assert first == d["CB_N_CONTACTS"], f"{name}.{n}"
            elif n in _TASK_FIELDS:
                assert first == d["CB_MAX_TASKS"], f"{name}.{n}"
            elif n in _SOLE_FIELDS:
                assert first == d["CB_N_SOLES"], f"{name}.{n}"
            elif n.endswith("quat_wb"):
                assert dims == ["4"]
                continue
            elif n in ("text", "target_name"):  # NUL-padded ASCII
                continue
            elif n == "sig":  # HMAC-SHA256 tag, CMD_AUTH_SIG_LEN (firmware/command/cmd_auth.h)
                assert dims == ["32"]
                continue
            else:
                assert dims == ["3"], f"{name}.{n}: unclassified array size {dims}"
                continue
            seen.add(n)
            assert all(x == "3" for x in dims[1:]), f"{name}.{n}"
    assert seen >= {"q_rad", "f_S_des_N", "task_link", "sole_force_N"}
