#!/usr/bin/env python3
"""Compare two WBC flight records (wbc.rec) field by field.

    tools/hil/rec_diff.py A B [--ignore FIELD ...] [--quiet]

A and B are wbc.rec files or run directories holding one. A record is a sequence of
u32 little-endian length + LCM-encoded cblcm.wbc_state (firmware/apps/wbc_fw_tlm.c), one
per WBC cycle in lockstep order; messages are decoded with tools/lcm/cblog.py, as
tools/hil/metrics.py does. For every field the tool prints the max |A - B| over all cycles
and elements and the first cycle (index and t_us of A) where they differ; NaNs compare
equal to NaNs. Different record lengths are reported and the common prefix compared.

Exit code: 0 identical (same length, every compared field equal), 1 different, 2 bad input.
"""
import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

from cbtools.hil import records
from cbtools.lcm import cblog


def read_rec(path):
    """wbc.rec (or a run directory holding one) -> dict field -> (N, ...) array."""
    path = records.rec_path(path)
    msgs = records.messages(path, strict=True)  # the one wbc.rec reader (records.py)
    if not msgs:
        raise ValueError(f"{path}: no records")
    types = {type(m) for m in msgs}
    if len(types) != 1:
        raise ValueError(f"{path}: mixed message types {sorted(t.__name__ for t in types)}")
    return cblog._stack(type(msgs[0]), msgs)


def diff(a, b, ignore=()):
    """Field-by-field comparison of two stacked records.

    Returns (rows, n_a, n_b): rows is a list of dicts {field, max_abs, first_cycle, first_t_us,
    n_cycles} for every numeric field present in both (first_cycle None when equal)."""
    n = min(len(a["t_us"]), len(b["t_us"]))
    rows = []
    for name in a:
        if name in ignore or name not in b:
            continue
        x, y = a[name][:n], b[name][:n]
        if x.dtype == object or y.dtype == object:
            continue  # decoded text copies of byte[] fields
        if x.shape != y.shape:
            raise ValueError(f"field {name}: shapes {x.shape} and {y.shape} differ")
        xf = x.reshape(n, -1).astype(np.float64)
        yf = y.reshape(n, -1).astype(np.float64)
        both_nan = np.isnan(xf) & np.isnan(yf)
        # exact comparison on the raw values (int64 t_us would lose bits as float64)
        neq = (x.reshape(n, -1) != y.reshape(n, -1)) & ~both_nan
        bad = np.flatnonzero(neq.any(axis=1))
        with np.errstate(invalid="ignore"):
            d = np.abs(xf - yf)
        d[both_nan] = 0.0
        d[neq & ~np.isfinite(d)] = np.inf  # NaN vs number
        first = int(bad[0]) if bad.size else None
        rows.append({"field": name, "max_abs": float(d.max()) if d.size else 0.0,
                     "first_cycle": first,
                     "first_t_us": int(a["t_us"][first]) if first is not None else None,
                     "n_cycles": int(bad.size)})
    return rows, len(a["t_us"]), len(b["t_us"])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--ignore", action="append", default=[], metavar="FIELD",
                    help="leave this field out (e.g. cycle_time_ns); repeatable")
    ap.add_argument("--quiet", action="store_true", help="print only the differing fields")
    args = ap.parse_args(argv)
    try:
        a, b = read_rec(args.a), read_rec(args.b)
        rows, na, nb = diff(a, b, set(args.ignore))
    except (OSError, ValueError) as e:
        print(f"rec_diff: {e}", file=sys.stderr)
        return 2
    n_diff = sum(r["first_cycle"] is not None for r in rows)
    print(f"cycles: A {na}, B {nb}" + ("" if na == nb else f" (compared the first {min(na, nb)})"))
    print(f"{'field':16s} {'max |A-B|':>12s} {'first cycle':>12s} {'t_us':>12s} {'cycles':>8s}")
    for r in rows:
        if r["first_cycle"] is None and args.quiet:
            continue
        fc = "-" if r["first_cycle"] is None else str(r["first_cycle"])
        ft = "-" if r["first_t_us"] is None else str(r["first_t_us"])
        print(f"{r['field']:16s} {r['max_abs']:12.6g} {fc:>12s} {ft:>12s} {r['n_cycles']:8d}")
    same = n_diff == 0 and na == nb
    print("identical" if same else f"{n_diff} field(s) differ" + ("" if na == nb else
                                                                   ", lengths differ"))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
