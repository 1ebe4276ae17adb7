#!/usr/bin/env python3
"""Real-time Linux WBC (REALTIME=1): cyclictest-style figures of the WBC's own 1 ms loop in a
real-time HIL run, idle and with the other core loaded (docs/performance.md "Real time").

    .venv/bin/python tools/hil/bench_rt.py [--scenario push_back] [--short] [--rt-cpu 1]
                                           [--rt-prio 80] [--cases idle,load]

Each case is one `tools/hil/run.py --realtime` run; its summary.json `realtime` section (the
WBC's exit log) is printed: wake-up latency (wake - deadline), the wait for the emulator's
inputs, compute time (inputs -> tick acknowledged), p50/p99/p99.9/max in us, overruns and
skipped deadlines. "load": `stress-ng --cpu 1 --taskset <other core>` if stress-ng is
installed (tools/setup.sh set "rt"), else a busy loop of this script pinned to the other core;
the load is bounded in time and stopped with the run. The load average before each case is
printed: on a shared machine "idle" is only as idle as the others let it be.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))

BUSY = ("import os, sys, time\n"
        "os.sched_setaffinity(0, {int(sys.argv[1])})\n"
        "end = time.monotonic() + float(sys.argv[2])\n"
        "while time.monotonic() < end:\n"
        "    pass\n")


def start_load(cpu, limit_s):
    """A CPU hog on `cpu`, ending by itself after limit_s (no orphan if this script dies)."""
    if shutil.which("stress-ng"):
        cmd = ["stress-ng", "--cpu", "1", "--taskset", str(cpu), "--timeout", f"{int(limit_s)}s",
               "--quiet"]
        what = f"stress-ng --cpu 1 --taskset {cpu}"
    else:
        cmd = [sys.executable, "-c", BUSY, str(cpu), str(limit_s)]
        what = f"busy loop pinned to CPU {cpu} (stress-ng not installed: tools/setup.sh set rt)"
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL), what


def fmt(h):
    if not h or not h.get("n"):
        return "no samples"
    return (f"p50 {h['p50_us']:.0f}  p99 {h['p99_us']:.0f}  p99.9 {h['p999_us']:.0f}  "
            f"max {h['max_us']:.1f} us  (n {h['n']})")


def one(args, case, tmp):
    d = os.path.join(tmp, case)
    cmd = [sys.executable, os.path.join(HERE, "run.py"), "--scenario", args.scenario,
           "--realtime", "--run-dir", d, "--quiet", "--no-plots", "--isolated"]
    cmd += ["--short"] if args.short else []
    cmd += ["--rt-cpu", str(args.rt_cpu), "--rt-prio", str(args.rt_prio)]
    load, what = None, "none"
    la = os.getloadavg()
    if case == "load":
        other = 0 if args.rt_cpu != 0 else 1
        load, what = start_load(other, 600)
    try:
        p = subprocess.run(cmd, capture_output=True, text=True,
                           env=dict(os.environ, CB_FREE_PORT="1"))
    finally:
        if load is not None:
            load.terminate()
            load.wait(timeout=10)
    try:
        s = json.load(open(os.path.join(d, "summary.json")))
    except OSError:
        print(p.stdout[-2000:], p.stderr[-2000:], file=sys.stderr)
        raise SystemExit(f"bench_rt: {case}: the run wrote no summary (exit {p.returncode})")
    rt = s.get("realtime", {})
    print(f"bench_rt: {case}: load average before {la[0]:.2f} {la[1]:.2f} {la[2]:.2f}; "
          f"load {what}")
    print(f"bench_rt: {case}: {s['scenario']} {s['duration_s']:g} s, RTF {s.get('rtf', 0):.3f}, "
          f"{'PASS' if s.get('pass') else 'FAIL'}; {rt.get('sched')} prio {rt.get('priority')}, "
          f"CPU {rt.get('cpu')} (affinity {rt.get('affinity')}), mlockall {rt.get('mlockall')}")
    for k in ("wake_latency", "input_wait", "compute"):
        print(f"bench_rt: {case}:   {k:13s} {fmt(rt.get(k))}")
    print(f"bench_rt: {case}:   overruns {rt.get('overruns')} of {rt.get('ticks')} ticks "
          f"({rt.get('overruns_input_late')} only through the wait for the emulator's inputs), "
          f"{rt.get('skipped_deadlines')} deadlines skipped")
    return {"case": case, "loadavg": la, "load": what, "rtf": s.get("rtf"),
            "pass": s.get("pass"), "realtime": rt}


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenario", default="push_back")
    ap.add_argument("--short", action="store_true")
    ap.add_argument("--rt-cpu", type=int, default=(os.cpu_count() or 1) - 1)
    ap.add_argument("--rt-prio", type=int, default=80)
    ap.add_argument("--cases", default="idle,load")
    ap.add_argument("--json", help="write the figures here")
    a = ap.parse_args(argv)
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for case in a.cases.split(","):
            out.append(one(a, case, tmp))
            time.sleep(1)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
