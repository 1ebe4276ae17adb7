#!/usr/bin/env python3
"""Push the robot of a running HIL emulator (CB_PUSH over LCM, docs/viewer.md).

    tools/hil/push.py [--at chest] [--dir back] [--impulse 20 | --force N] [--duration 0.2]
                      [--profile half_sine|step] [--point X,Y,Z] [--t T] [--url URL]
    make push AT=chest DIR=back IMPULSE=20

--dir: back, forward, left, right, up, down or a vector "x,y,z" (world frame, normalised).
--impulse (N s) gives the peak force of the profile: half-sine F = I pi / (2 T), step F = I / T.
--t: simulated start time (s); default: at the emulator's next step. Everything is checked
before anything is sent (nothing half-applied); then the tool waits until the emulator's
CB_TRUTH shows the force acting and confirms it, or says why not. Exit 0 applied, 1 not
confirmed, 2 bad arguments / no run.

CB_PUSH is not signed (issue 11, docs/faults.md "Who may command the robot"): it is an input of
the test rig, the emulated outside world pushing the robot, not a command the robot obeys; no
process of the robot reads it (only the emulator, cbsim), and a real robot has no such channel.
Signing it would protect nothing the robot does. Commands to the robot (CB_CMD) are signed.
"""
import argparse
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
from cbtools.hil import live

ROOT = live.ROOT
DIRS = {"back": (-1, 0, 0), "backward": (-1, 0, 0), "forward": (1, 0, 0), "front": (1, 0, 0),
        "left": (0, 1, 0), "right": (0, -1, 0), "up": (0, 0, 1), "down": (0, 0, -1)}
ALIASES = {"torso": "chest", "hip": "pelvis", "hips": "pelvis"}
# default application points (link frame, m): the scenarios' torso push point, else the origin
POINTS = {"chest": (0.0, 0.0, 0.25), "pelvis": (0.0, 0.0, 0.05), "head": (0.0, 0.0, 0.12)}
MAX_IMPULSE_NS, MAX_FORCE_N = 200.0, 2000.0


def link_names():
    """Link names by firmware link index (cb_links[] / CB_L_*): the root, then the child of
    joint k at k + 1, joints in firmware order (proto/model/cb_actuators.json)."""
    import json
    import xml.etree.ElementTree as ET
    root = ET.parse(os.path.join(ROOT, "proto", "model", "cb.urdf")).getroot()
    child = {j.get("name"): j.find("child").get("link") for j in root.findall("joint")}
    children = set(child.values())
    base = [ln.get("name") for ln in root.findall("link") if ln.get("name") not in children]
    act = json.load(open(os.path.join(ROOT, "proto", "model", "cb_actuators.json")))
    return base + [child[a["joint"]] for a in act["actuators"]]


def vec3(text, what):
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise ValueError(f"{what}: expected three finite numbers 'x,y,z', got {text!r}")
    return v


def plan(a):
    """Checked push from the arguments: dict(link, link_name, point, force, duration,
    profile). Raises ValueError with a readable message."""
    names = link_names()
    at = ALIASES.get(a.at, a.at)
    if at not in names:
        raise ValueError(f"--at {a.at!r}: not a link of CB; use one of: {', '.join(names)}"
                         f" (or {', '.join(ALIASES)})")
    if a.dir in DIRS:
        d = DIRS[a.dir]
    else:
        try:
            d = vec3(a.dir, "--dir")
        except ValueError:
            raise ValueError(f"--dir {a.dir!r}: use {', '.join(DIRS)} or a vector 'x,y,z'") \
                from None
    n = math.sqrt(sum(x * x for x in d))
    if n < 1e-9:
        raise ValueError("--dir: the direction vector is zero")
    d = [x / n for x in d]
    if a.profile not in ("half_sine", "step"):
        raise ValueError(f"--profile {a.profile!r}: half_sine or step")
    if not (math.isfinite(a.duration) and 0.01 <= a.duration <= 2.0):
        raise ValueError(f"--duration {a.duration}: must be 0.01 .. 2 s")
    if (a.impulse is None) == (a.force is None):
        raise ValueError("give exactly one of --impulse (N s) or --force (peak N)")
    if a.impulse is not None:
        if not (math.isfinite(a.impulse) and 0.0 < a.impulse <= MAX_IMPULSE_NS):
            raise ValueError(f"--impulse {a.impulse}: must be > 0 and <= {MAX_IMPULSE_NS} N s")
        peak = a.impulse * (math.pi / (2 * a.duration) if a.profile == "half_sine"
                            else 1.0 / a.duration)
    else:
        peak = a.force
    if not (math.isfinite(peak) and 0.0 < peak <= MAX_FORCE_N):
        raise ValueError(f"peak force {peak:.1f} N: must be > 0 and <= {MAX_FORCE_N} N "
                         "(lower --impulse or lengthen --duration)")
    point = vec3(a.point, "--point") if a.point else list(POINTS.get(at, (0.0, 0.0, 0.0)))
    if max(abs(x) for x in point) > 1.0:
        raise ValueError("--point: more than 1 m from the link origin")
    if a.t is not None and not (math.isfinite(a.t) and a.t >= 0.0):
        raise ValueError(f"--t {a.t}: a simulated time >= 0 s")
    impulse = peak * (2 * a.duration / math.pi if a.profile == "half_sine" else a.duration)
    return {"link": names.index(at), "link_name": at, "point": point,
            "force": [peak * x for x in d], "peak": peak, "impulse": impulse,
            "duration": a.duration, "profile": a.profile, "t": a.t}


def send(lc, p, seq=1):
    """Publish the push; returns the message."""
    from cbtools.lcm.lcmtypes import push
    m = push()
    m.t_us = 0 if p["t"] is None else int(round(p["t"] * 1e6))
    m.seq = seq
    m.link = p["link"]
    m.point_link_m = list(p["point"])
    m.force_w_N = list(p["force"])
    m.duration_us = int(round(p["duration"] * 1e6))
    m.profile = push.PROFILE_HALF_SINE if p["profile"] == "half_sine" else push.PROFILE_STEP
    lc.publish("CB_PUSH", m.encode())
    return m


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--at", default="chest", help="link name (default chest)")
    ap.add_argument("--dir", default="back", help="direction (default back)")
    ap.add_argument("--impulse", type=float, default=None, help="N s (default 20)")
    ap.add_argument("--force", type=float, default=None, help="peak force, N")
    ap.add_argument("--duration", type=float, default=0.2, help="s (default 0.2)")
    ap.add_argument("--profile", default="half_sine")
    ap.add_argument("--point", default=None, help="x,y,z in the link frame, m")
    ap.add_argument("--t", type=float, default=None, help="simulated start time, s")
    ap.add_argument("--url", default=None, help="LCM URL (default $LCM_DEFAULT_URL or 7700 hub)")
    ap.add_argument("--timeout", type=float, default=5.0)
    a = ap.parse_args(argv)
    if a.impulse is None and a.force is None:
        a.impulse = 20.0
    return a


def main(argv):
    a = parse_args(argv)
    try:
        p = plan(a)
    except ValueError as e:
        print(f"push: {e}", file=sys.stderr)
        return 2
    from cbtools.lcm.lcmtypes import truth
    try:
        lc = live.connect(a.url)
    except live.LiveError as e:
        print(f"push: {e}", file=sys.stderr)
        return 2
    t0 = live.wait_for(lc, "CB_TRUTH", truth.decode, timeout=3.0)
    if t0 is None:
        print(f"push: no CB_TRUTH on {live.url_of(a.url)} within 3 s: no emulator running "
              "there (start `make hil run SCENARIO=interactive`)", file=sys.stderr)
        return 2
    if p["t"] is not None and p["t"] < t0.t_us * 1e-6:
        print(f"push: --t {p['t']:.3f} s is in the past (emulator at {t0.t_us * 1e-6:.3f} s)",
              file=sys.stderr)
        return 2
    send(lc, p, seq=int(t0.seq))
    print(f"push: sent {p['profile'].replace('_', '-')} push on {p['link_name']} at "
          f"{p['point']} m: peak {p['peak']:.1f} N toward [{', '.join(f'{x:+.2f}' for x in p['force'])}]"
          f" N, {p['duration']:.3f} s, impulse {p['impulse']:.1f} N s")
    seen = live.wait_for(lc, "CB_TRUTH", truth.decode,
                         pred=lambda m: m.push_active and m.push_link == p["link"],
                         timeout=a.timeout + (0 if p["t"] is None else
                                             max(0.0, p["t"] - t0.t_us * 1e-6)))
    if seen is None:
        print("push: NOT confirmed: the emulator's CB_TRUTH never showed it acting (rejected? "
              "see the run's emulator.log)", file=sys.stderr)
        return 1
    f = seen.ext_force_N
    print(f"push: APPLIED: acting at t = {seen.t_us * 1e-6:.3f} s (simulated), "
          f"force now [{f[0]:+.1f}, {f[1]:+.1f}, {f[2]:+.1f}] N at "
          f"[{seen.ext_point_w[0]:.2f}, {seen.ext_point_w[1]:.2f}, {seen.ext_point_w[2]:.2f}] m")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
