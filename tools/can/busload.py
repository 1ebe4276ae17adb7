#!/usr/bin/env python3
"""Bus load per bus from candump -l logs (one bus per log, or several interfaces in one log).

    .venv/bin/python tools/can/busload.py [--json] [--nominal BPS] [--data BPS] LOG...
    .venv/bin/python tools/can/busload.py --budget      (the docs/can.md budget, from the layout)

Load = time the frames occupy the bus / trace duration (first to last frame plus one period of
the most frequent ID); printed with worst-case and with exact bit stuffing (cbtrace.py)."""
import argparse
import collections
import json
import os
import sys

from cbtools.can import cb_can_layout as L
from cbtools.can import cbtrace


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("logs", nargs="*")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--budget", action="store_true")
    ap.add_argument("--nominal", type=int, default=L.NOMINAL_BITRATE)
    ap.add_argument("--data", type=int, default=L.DATA_BITRATE)
    a = ap.parse_args(argv)
    if a.budget:
        rows = cbtrace.budget()
        if a.json:
            print(json.dumps(rows))
            return 0
        print("bus          frames/ms  busy us/ms  load (worst-case stuffing, %d/%d kbit/s)"
              % (L.NOMINAL_BITRATE // 1000, L.DATA_BITRATE // 1000))
        for bus, (n, us, load) in rows.items():
            print("%-12s %9d  %10.2f  %5.1f %%" % (bus, n, us, 100 * load))
        return 0
    per_bus = collections.OrderedDict()
    for path in a.logs:
        for m in cbtrace.read_log(path):
            per_bus.setdefault(m.channel or os.path.basename(path), []).append(m)
    out = {bus: cbtrace.bus_load(msgs, nominal=a.nominal, data=a.data)
           for bus, msgs in per_bus.items()}
    if a.json:
        print(json.dumps(out))
        return 0
    print("bus       frames  duration s  load worst  load exact")
    for bus, r in out.items():
        print("%-8s %7d  %10.3f  %8.1f %%  %8.1f %%" % (bus, r["frames"], r["duration_s"],
                                                     100 * r["load_worst"], 100 * r["load_exact"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
