#!/usr/bin/env python3
"""Whole-HIL real-time factor: emulator + 34 joint loops + WBC + CAN vbus + LCM, lockstep,
on this machine. Runs the full push_back scenario (14 s simulated) without pacing and reports
simulated time / wall time of the stepping phase, as the emulator measures it.

    .venv/bin/python tools/hil/bench_hil.py [--scenario push_back] [--repeat 2]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))


def main(argv):
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="push_back")
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args(argv)
    rtfs = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(a.repeat):
            d = os.path.join(tmp, str(i))
            subprocess.run([sys.executable, os.path.join(HERE, "run.py"), "--scenario",
                            a.scenario, "--run-dir", d, "--quiet", "--no-plots"],
                           capture_output=True, text=True,
                           env=dict(os.environ, CB_FREE_PORT="1"))
            s = json.load(open(os.path.join(d, "summary.json")))
            rtfs.append(s["rtf"])
            print(f"bench_hil: run {i + 1}: {a.scenario} {s['duration_s']:g} s simulated, "
                  f"RTF {s['rtf']:.2f}, {'PASS' if s['pass'] else 'FAIL'}, "
                  f"CAN load max {100 * max(v['load_worst'] for v in s['bus_load'].values()):.1f} %")
    print(f"bench_hil: whole-HIL real-time factor (lockstep, 2 cores): min {min(rtfs):.2f}, "
          f"max {max(rtfs):.2f} over {len(rtfs)} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
