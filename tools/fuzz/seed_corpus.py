#!/usr/bin/env python3
"""Seed the fuzz corpora (tests/fuzz/corpus/<target>/) and dictionaries (tests/fuzz/dict/)
from a real HIL run and the shipped scenario files (docs/faults.md "Fuzzing").

    tools/fuzz/seed_corpus.py [--run RUN_DIR] [--out tests/fuzz]

RUN_DIR is a finished `tools/hil/run.py` run (CAN traces <bus>.log in candump -l format,
lcm.log); without it a short push_back run is made first (isolated, about a minute). Seeds:
  can_vbus, can_socketcan  frames of the run's CAN traces (commands and states of every bus),
                           in the harnesses' input layouts (vbus ring records / recvmsg reads)
  lcm_cmd                  CB_CMD messages encoded by python-lcm (lcm-gen's Python, not the C
                           under test): the scenario's command timeline and `make cmd` commands,
                           stamped with the run's CB_STATE times, CoM targets from its CB_WBC
  scenario_cfg, operator_script, fault_plan   the shipped hil/scenarios/*.json, and for the
                           fault plan one `faults` entry per kind of cb_fault_plan.c's table
  wbc_probe_json           probe request lines built from the run's CB_STATE / CB_WBC
  lockstep_hdr             the segment cb_ls_create makes (build/fuzz/bin/ls_header_seed) and
                           variants (short, other version / model, unterminated fault text)
Files named regress-* (crash reproducers) are kept; every other seed is rewritten.
Dictionaries: the JSON keys each loader looks up, taken from its source.
"""
import argparse
import glob
import json
import os
import re
import struct
import subprocess
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))

BUSES = ["r_leg", "l_leg", "torso_neck", "r_arm", "l_arm"]
CANFD_MTU = 72


def read_candump(path, limit=None):
    """(t_s, can_id, flags, data) of a candump -l log (classic 'ID#hex' or FD 'ID##Fhex')."""
    out = []
    with open(path) as f:
        for line in f:
            m = re.match(r"\((\d+\.\d+)\)\s+\S+\s+([0-9A-Fa-f]+)(##?)([0-9A-Fa-f]*)", line)
            if not m:
                continue
            t, ident, sep, hexd = float(m.group(1)), int(m.group(2), 16), m.group(3), m.group(4)
            flags = 0
            if sep == "##":
                flags = int(hexd[0], 16) | 0x04  # BRS/ESI nibble, + FDF
                hexd = hexd[1:]
            if len(m.group(2)) > 3:
                ident |= 0x80000000
            out.append((t, ident, flags, bytes.fromhex(hexd)))
            if limit and len(out) >= limit:
                break
    return out


def frame72(can_id, flags, data):
    return struct.pack("<IBBBB", can_id, len(data), flags, 0, 0) + data + bytes(64 - len(data))


def clear(d):
    os.makedirs(d, exist_ok=True)
    for p in glob.glob(os.path.join(d, "*")):
        if not os.path.basename(p).startswith("regress-"):
            os.remove(p)


def write(d, name, blob):
    with open(os.path.join(d, name), "wb") as f:
        f.write(blob)


def can_seeds(run, out):
    """Groups of consecutive frames of each bus, at a few moments of the run."""
    groups = []
    for b in BUSES:
        frames = read_candump(os.path.join(run, f"{b}.log"), limit=40000)
        # one bus period is one command + its boards' states: take groups at 5 moments
        for k, start in enumerate((0, len(frames) // 4, len(frames) // 2, 3 * len(frames) // 4,
                                   len(frames) - 16)):
            groups.append((f"{b}-{k}", BUSES.index(b), frames[max(0, start):max(0, start) + 8 + 2 * k]))
    vb, sc = os.path.join(out, "corpus", "can_vbus"), os.path.join(out, "corpus", "can_socketcan")
    clear(vb)
    clear(sc)
    for name, bus, g in groups:
        if not g:
            continue
        t0 = g[-1][0]
        now_ms = int(round(t0 * 1000)) + 1
        # vbus: [flags][now_ms u32][ticket base u32][lag u8] + [kind][t_us][port][frame]
        blob = struct.pack("<BIIB", bus << 1, now_ms, 1000 + len(name), 0)
        for (t, ident, flags, data) in g:
            blob += struct.pack("<BQQ", 0, int(round(t * 1e6)), 3) + frame72(ident, flags, data)
        write(vb, f"trace-{name}", blob)
        # socketcan: [bus][now_ms u32] + [sel][canfd_frame]
        blob = struct.pack("<BI", bus, now_ms)
        for (t, ident, flags, data) in g:
            blob += bytes([0]) + frame72(ident, flags & 0x03, data)
        write(sc, f"trace-{name}", blob)
    return len(groups)


def can_regressions(run, out):
    """The inputs of the CAN bugs the fuzzers found (docs/faults.md), rebuilt on a real state
    frame of the run in the current input layouts (they are replayed by every fuzz run)."""
    frames = read_candump(os.path.join(run, "r_leg.log"), limit=200)
    t, ident, flags, data = next(f for f in frames if 0x200 <= f[1] < 0x300 and any(f[3]))
    now_ms = int(round(t * 1000)) + 1
    vb, sc = os.path.join(out, "corpus", "can_vbus"), os.path.join(out, "corpus", "can_socketcan")

    def vbus(*records):
        blob = struct.pack("<BIIB", 0, now_ms, 77, 0)
        for (t_us, frame) in records:
            blob += struct.pack("<BqQ", 0, t_us, 3) + frame
        return blob
    # a record whose length is no CAN payload length: classic with 42 bytes, FD with 200
    classic42 = bytearray(frame72(ident, 0, data)); classic42[4] = 42
    fd200 = bytearray(frame72(ident, flags, data)); fd200[4] = 200
    write(vb, "regress-record-classic-len42", vbus((int(t * 1e6), bytes(classic42))))
    write(vb, "regress-record-fd-len200", vbus((int(t * 1e6), bytes(fd200))))
    # a record stamped INT64_MIN: the age check overflowed (now - t_us)
    write(vb, "regress-record-t-int64-min", vbus((-2**63, frame72(ident, flags, data))))
    # a standard ID with junk in bits 11..28 was taken for the CB ID in its low 11 bits
    write(sc, "regress-sff-id-junk-bits",
          struct.pack("<BI", 0, now_ms) + bytes([0]) + frame72(ident | 0x0C0C8000, flags & 3, data))
    return 4


def lcm_frames(run):
    import lcm
    from cbtools.lcm.lcmtypes import robot_state, wbc_state
    states, wbcs = [], []
    for e in lcm.EventLog(os.path.join(run, "lcm.log"), "r"):
        if e.channel == "CB_STATE" and len(states) < 400:
            states.append(robot_state.decode(e.data))
        elif e.channel == "CB_WBC" and len(wbcs) < 6000:
            wbcs.append(wbc_state.decode(e.data))
    return states, wbcs


def lcm_seeds(run, out, states, wbcs):
    from cbtools.lcm.lcmtypes import command as C
    d = os.path.join(out, "corpus", "lcm_cmd")
    clear(d)
    with open(os.path.join(ROOT, "hil", "scenarios", "push_back.json")) as f:
        scen = json.load(f)
    g = scen.get("gains", {})
    modes = {"IDLE": C.MODE_IDLE, "GCOMP_HUNG": C.MODE_GCOMP_HUNG, "GCOMP": C.MODE_GCOMP,
             "BALANCE": C.MODE_BALANCE, "FAULT": C.MODE_FAULT}
    com = list(wbcs[-1].com_w) if wbcs else [0.0, 0.0, 0.87]
    seq = [0]

    def msg(t_us, mode, mask=0, **kw):
        m = C()
        seq[0] += 1
        m.t_us, m.seq, m.arm_key, m.mode, m.set_mask = t_us, seq[0], C.ARM_KEY, mode, mask
        m.task_link = [-1] * 4
        for k, v in kw.items():
            setattr(m, k, v)
        return m.encode()

    ts = [s.t_us for s in states] or [1000 * i for i in range(400)]
    gains = dict(kp_com_N_m=[g.get("kp_com_xy_N_m", 100.0)] * 2 + [g.get("kp_com_z_N_m", 5000.0)],
                 kd_com_N_s_m=[g.get("kd_com_xy_N_s_m", 50.0)] * 2 + [g.get("kd_com_z_N_s_m", 500.0)],
                 kp_rot_Nm_rad=[1000.0] * 3, kd_rot_Nm_s_rad=[100.0] * 3)
    # the scenario's timeline, as the operator would send it over LCM
    timeline = [msg(ts[int(c["t_s"] * 1000) % len(ts)], modes[c["mode"]], C.SET_GAINS, **gains)
                for c in scen["commands"]]
    com_t = [com[0] + 0.01, com[1], com[2]]
    extra = {
        "com": msg(ts[-1], C.MODE_KEEP, C.SET_COM, com_target_w=com_t),
        "gains": msg(ts[-1], C.MODE_KEEP, C.SET_GAINS, **gains),
        "damping": msg(ts[-1], C.MODE_KEEP, C.SET_DAMPING, damping_Nm_s_rad=[2.0] * 34),
        "task": msg(ts[-1], C.MODE_KEEP, C.SET_TASKS,
                    task_link=[-1, 14, -1, -1], task_pos_w=[[0, 0, 0], [0.3, 0.3, 1.0], [0, 0, 0],
                                                            [0, 0, 0]],
                    task_kp_N_m=[0, 2000.0, 0, 0], task_kd_N_s_m=[0, 100.0, 0, 0]),
        "fault": msg(ts[-1], C.MODE_FAULT),
        "idle": msg(ts[-1], C.MODE_IDLE),
        "all": msg(ts[-1], C.MODE_KEEP, C.SET_COM | C.SET_GAINS | C.SET_DAMPING,
                   com_target_w=com_t, damping_Nm_s_rad=[8.0] * 34, **gains),
    }
    ctl = bytes([1])  # feet support, now = the command's t_us
    n = 0
    write(d, "timeline", b"".join(ctl + m for m in timeline)); n += 1
    for k, m in extra.items():
        write(d, f"single-{k}", ctl + m); n += 1
        write(d, f"timeline-{k}", b"".join(ctl + x for x in timeline) + ctl + m); n += 1
    write(d, "timeline-stop-idle-rearm", b"".join(ctl + m for m in timeline) + ctl + extra["fault"]
          + ctl + extra["idle"] + b"".join(ctl + m for m in timeline)); n += 1
    write(d, "unarmed", ctl + msg(ts[0], C.MODE_GCOMP) .replace(
        struct.pack(">i", C.ARM_KEY), struct.pack(">i", 0), 1)); n += 1
    return n


def json_seeds(out):
    scen = sorted(glob.glob(os.path.join(ROOT, "hil", "scenarios", "*.json"))
                  + glob.glob(os.path.join(ROOT, "tests", "hil", "scenarios", "*.json")))
    for t in ("scenario_cfg", "operator_script", "fault_plan"):
        d = os.path.join(out, "corpus", t)
        clear(d)
        for p in scen:
            with open(p, "rb") as f:
                write(d, "scenario-" + os.path.basename(p), f.read())
    # the fault plan: one entry per kind of cb_fault_plan.c's table, with every parameter
    src = open(os.path.join(ROOT, "firmware", "port", "hil", "cb_fault_plan.c")).read()
    kinds = re.findall(r'\{"(\w+)", L_\w+, T_(\w+), (\d), \{([^}]*)\}, \{([^}]*)\}', src)
    target = {"BUS": ("bus", "r_leg"), "JNT": ("joint", None), "AX": ("axis", "x"), "NO": None}
    jname = "r_knee"  # a joint of cb_model.c (cb_joints[].name)
    entries = []
    for name, tgt, n, keys, defs in kinds:
        e = {"kind": name, "t_s": 2.0, "dur_s": 1.0}
        if target[tgt]:
            e[target[tgt][0]] = target[tgt][1] or jname
        ks = [k.strip().strip('"') for k in keys.split(",")][:int(n)]
        ds = [float(x) for x in defs.split(",")][:int(n)]
        for k, v in zip(ks, ds):
            e[k] = v
        entries.append(e)
    d = os.path.join(out, "corpus", "fault_plan")
    base = json.load(open(os.path.join(ROOT, "hil", "scenarios", "push_back.json")))
    for i in range(0, len(entries), 4):
        s = dict(base, faults=entries[i:i + 4], seed=7)
        write(d, f"faults-{i // 4:02d}", json.dumps(s, indent=1).encode())
    write(d, "faults-all", json.dumps({"faults": entries[:28]}).encode())
    return len(scen), len(entries)


def probe_seeds(out, states, wbcs):
    d = os.path.join(out, "corpus", "wbc_probe_json")
    clear(d)
    modes = {0: "idle", 1: "hung", 2: "gcomp", 3: "balance"}
    n = 0
    for i in range(0, len(states), max(1, len(states) // 12)):
        s = states[i]
        w = wbcs[min(len(wbcs) - 1, i * 10)] if wbcs else None
        line = {"t_us": s.t_us, "q": list(s.q_rad), "dq": list(s.dq_rad_s),
                "quat": list(s.base_quat_wb), "omega": list(s.gyro_b_rad_s)}
        if w is not None:
            line.update(mode=modes.get(w.mode, "balance"), com_target=list(w.com_des_w),
                        contacts=[int(c) for c in w.contact_active])
        if n % 3 == 1:
            line.update(imu=True, gyro=list(s.gyro_b_rad_s), accel=list(s.accel_b_m_s2),
                        gains={"kp_xy": 400.0, "kd_xy": 300.0, "kp_z": 0.0, "kd_z": 500.0})
        if n % 3 == 2:
            line.update(flags=["inertia", "ff", "yaw"], tasks=[
                {"index": 0, "target": [0.3, -0.3, 1.0], "kp": 2000, "kd": [100, 100, 100],
                 "ff": [0, 0, 0]}], dump_inertia=False)
        write(d, f"line-{n:02d}", json.dumps(line).encode())
        n += 1
    write(d, "line-degenerate", b'{"q": [NaN, Infinity, -Infinity, null], "reset": true, '
          b'"mode": "hung", "note": "a \\"quoted\\" \\\\ \\/ \\n \\t"}')
    return n + 1


def ls_seeds(out):
    d = os.path.join(out, "corpus", "lockstep_hdr")
    clear(d)
    helper = os.path.join(ROOT, "build", "fuzz", "bin", "ls_header_seed")
    seg_path = os.path.join(d, "segment-created")
    subprocess.run([helper, seg_path], check=True)
    seg = open(seg_path, "rb").read()
    magic, version, nj, div = struct.unpack_from("<IIII", seg)
    write(d, "segment-short", seg[:len(seg) // 2])
    write(d, "segment-unpublished", bytes(4) + seg[4:])
    write(d, "segment-other-version", struct.pack("<IIII", magic, version + 1, nj, div) + seg[16:])
    write(d, "segment-other-model", struct.pack("<IIII", magic, version, nj - 1, div) + seg[16:])
    write(d, "segment-other-divisor", struct.pack("<IIII", magic, version, nj, div + 1) + seg[16:])
    write(d, "segment-fault-unterminated", seg[:-160] + b"F" * 160 if len(seg) >= 160 else seg)
    return 7


def dicts(out):
    """The JSON keys each loader looks up (string literals of its source) + JSON tokens."""
    srcs = {"scenario_cfg": ["hil/apps/scenario_cfg.c"],
            "operator_script": ["hil/operator/operator_script.c"],
            "fault_plan": ["firmware/port/hil/cb_fault_plan.c"],
            "wbc_probe_json": ["tools/wbc_probe/wbc_probe.c"]}
    tokens = ['"{"', '"}"', '"["', '"]"', '":"', '","', '"\\""', '"true"', '"false"', '"null"',
              '"-1e308"', '"1e308"', '"NaN"', '"Infinity"', '"0.5"', '"-0"', '"1e-300"']
    os.makedirs(os.path.join(out, "dict"), exist_ok=True)
    for t, files in srcs.items():
        words = set()
        for p in files:
            text = open(os.path.join(ROOT, p)).read()
            words |= set(re.findall(r'"([A-Za-z_][A-Za-z0-9_]{1,40})"', text))
        if t in ("scenario_cfg", "operator_script", "fault_plan"):
            # names the loaders resolve: links, joints, buses
            model = open(os.path.join(ROOT, "build", "gen", "cb_model.c")).read()
            words |= set(re.findall(r'\{"([a-z][A-Za-z_0-9]+)", ', model))
            words |= set(BUSES)
        with open(os.path.join(out, "dict", f"{t}.dict"), "w") as f:
            f.write(f"# {t}: JSON keys and names looked up by {', '.join(files)} "
                    "(tools/fuzz/seed_corpus.py)\n")
            for tok in tokens:
                f.write(tok + "\n")
            for w in sorted(words):
                f.write(f'"\\"{w}\\""\n')
    return len(srcs)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--run", help="a finished HIL run directory")
    ap.add_argument("--out", default=os.path.join(ROOT, "tests", "fuzz"))
    a = ap.parse_args(argv)
    run = a.run
    if run is None:
        run = os.path.join(ROOT, "build", "fuzz", "seed-run")
        subprocess.run([sys.executable, os.path.join(ROOT, "tools", "hil", "run.py"), "--scenario",
                        "push_back", "--short", "--isolated", "--no-plots", "--quiet",
                        "--run-dir", run], check=True)
    states, wbcs = lcm_frames(run)
    print(f"seed_corpus: run {run}: {len(states)} CB_STATE, {len(wbcs)} CB_WBC")
    print(f"seed_corpus: can: {can_seeds(run, a.out)} frame groups per backend")
    print(f"seed_corpus: can: {can_regressions(run, a.out)} regression inputs")
    print(f"seed_corpus: lcm_cmd: {lcm_seeds(run, a.out, states, wbcs)} command sequences")
    ns, nk = json_seeds(a.out)
    print(f"seed_corpus: {ns} scenario files per JSON loader, {nk} fault kinds")
    print(f"seed_corpus: wbc_probe_json: {probe_seeds(a.out, states, wbcs)} lines")
    print(f"seed_corpus: lockstep_hdr: {ls_seeds(a.out)} segments")
    print(f"seed_corpus: {dicts(a.out)} dictionaries")


if __name__ == "__main__":
    main(sys.argv[1:])
