#!/usr/bin/env python3
"""Run a few named cases of a fault campaign (default hil/campaigns/faults.yaml) as isolated
lean HIL runs, two at a time, and classify each on the emulator's truth exactly as `make
faults` does (tools/hil/faults.py classify): a quick way to re-measure the cases a change
touches without the whole campaign (docs/faults.md).

    .venv/bin/python tools/hil/fault_cases.py board_dead_leg bus_off_arm_0.5s [--out DIR]
"""
import argparse
import json
import os
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def main(argv=None):
    import yaml
    from cbtools.hil import campaign, faults, scenario as scen
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("cases", nargs="+")
    ap.add_argument("--campaign", default=os.path.join(ROOT, "hil", "campaigns", "faults.yaml"))
    ap.add_argument("--out", default=None)
    ap.add_argument("-j", type=int, default=2)
    a = ap.parse_args(argv)
    c = yaml.safe_load(open(a.campaign))

    def base():
        s = scen.load(c.get("scenario", "push_back"))
        s["duration_s"] = float(c["duration_s"])
        return s
    items = [(cs, s) for cs, s in faults.scenarios(c, base) if cs["name"] in a.cases]
    missing = set(a.cases) - {cs["name"] for cs, _ in items}
    if missing:
        sys.exit(f"fault_cases: no such case in {a.campaign}: {', '.join(sorted(missing))}")
    out = a.out or tempfile.mkdtemp(prefix="cb_fault_cases.")

    def one(item):
        cs, s = item
        key, r = campaign.run_one(ROOT, s, out, "local")
        row = {"case": cs["name"], "target": cs.get("target", [])}
        row.update(faults.classify(os.path.join(out, "runs", key), s, r))
        row["run_dir"] = os.path.join(out, "runs", key)
        return row
    with ThreadPoolExecutor(max_workers=max(1, a.j)) as ex:
        rows = list(ex.map(one, items))
    for r in rows:
        print(json.dumps(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
