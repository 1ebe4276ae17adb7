"""Independent reader of proto/lcm/*.lcm for the tests: member list, encoded size and the
LCM fingerprint computed from the published algorithm (lcm-gen lcmgen.c, lcm_struct_hash),
without using lcm-gen's output."""
import glob
import os
import re

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
PRIM_SIZE = {"int8_t": 1, "int16_t": 2, "int32_t": 4, "int64_t": 8, "float": 4, "double": 8,
             "boolean": 1, "byte": 1}
_MEMBER = re.compile(r"^\s*([A-Za-z_][\w.]*)\s+([A-Za-z_]\w*)\s*((?:\[\s*\w+\s*\])*)\s*;")


def parse(path):
    """-> (struct name, [(type, name, [dims...]), ...]) ignoring comments and consts."""
    text = open(path).read()
    text = re.sub(r"//[^\n]*", "", text)
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    name = re.search(r"struct\s+(\w+)", text).group(1)
    body = text[text.index("{") + 1:text.rindex("}")]
    members = []
    for stmt in body.split(";"):
        stmt = stmt.strip()
        if not stmt or stmt.startswith("const"):
            continue
        m = _MEMBER.match(stmt + ";")
        assert m, f"cannot parse member {stmt!r} in {path}"
        dims = re.findall(r"\[\s*(\w+)\s*\]", m.group(3))
        members.append((m.group(1), m.group(2), dims))
    return name, members


def all_types():
    return dict(parse(p) for p in sorted(glob.glob(os.path.join(ROOT, "proto", "lcm", "*.lcm"))))


def _s64(v):
    v &= (1 << 64) - 1
    return v - (1 << 64) if v >> 63 else v


def _upd(v, c):
    # C: v = ((v<<8) ^ (v>>55)) + c, on int64_t with arithmetic shift; c is a (signed) char
    c = c - 256 if c > 127 else c
    return _s64(((v << 8) ^ (v >> 55)) + c)


def _upd_str(v, s):
    v = _upd(v, len(s))
    for ch in s.encode():
        v = _upd(v, ch)
    return v


def fingerprint(members):
    """Packed 64-bit fingerprint of a struct with primitive members only."""
    v = 0x12345678
    for t, n, dims in members:
        assert t in PRIM_SIZE, "nested types not used in CB"
        v = _upd_str(v, n)
        v = _upd_str(v, t)
        v = _upd(v, len(dims))
        for d in dims:
            v = _upd(v, 0 if d.isdigit() else 1)  # LCM_CONST = 0, LCM_VAR = 1
            v = _upd_str(v, d)
    u = v & ((1 << 64) - 1)
    return ((u << 1) & ((1 << 64) - 1)) + (u >> 63)


def encoded_size(members):
    n = 8  # fingerprint
    for t, _, dims in members:
        k = 1
        for d in dims:
            k *= int(d)
        n += PRIM_SIZE[t] * k
    return n
