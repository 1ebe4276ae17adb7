#!/usr/bin/env python3
"""Check a recorded CAN run (per-bus candump -l logs, bus i = i-th log) against proto/cb.dbc:
command frames at the expected period on every bus, one state frame per joint per cycle, every
state consistent with the command it answers, bus load below 50 % (lockstep traces).

    .venv/bin/python tools/can/check_trace.py --cycles N [--realtime] [--inject] LOG0 ... LOG4
"""
import argparse
import json
import os
import sys

import cantools

from cbtools.can import cb_can_layout as L
from cbtools.can import cbtrace


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("logs", nargs=len(L.BUSES))
    ap.add_argument("--cycles", type=int, required=True)
    ap.add_argument("--period-us", type=float, default=L.CYCLE_US)
    ap.add_argument("--realtime", action="store_true", help="wall-clock stamps: period tolerance")
    ap.add_argument("--inject", action="store_true", help="the run injected bad frames (-x)")
    ap.add_argument("--max-period-factor", type=float, default=1.25,
                    help="real-time runs: upper bound of the median period (0: none)")
    ap.add_argument("--dbc", default=os.path.join(L.ROOT, "proto", "cb.dbc"))
    a = ap.parse_args(argv)
    db = cantools.database.load_file(a.dbc)
    logs = {b: cbtrace.read_log(p) for b, p in enumerate(a.logs)}
    problems, report = cbtrace.check_traffic(logs, db, a.cycles, a.period_us,
                                             lockstep=not a.realtime, inject=a.inject,
                                             max_period_factor=a.max_period_factor or None)
    print(json.dumps(report, indent=1))
    for p in problems:
        print("PROBLEM:", p)
    print("check_trace: %s" % ("OK" if not problems else "%d problems" % len(problems)))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
