"""The `faults` block of summary.json (issue 11, docs/faults.md "Detection and responses").

    {"injected": [{"kind", "t_s", "dur_s", "target", "params"}],
     "detected": [{"t_s", "source", "kind", "target", "reaction", "latency_ms", "injected"}],
     "nan_blocked": {"valve": n, "can": n},
     "records_lost": n}

- injected: the scenario's `faults` list as the fault plan reads it (firmware/port/hil/
  cb_fault_plan.h): target = the "bus" / "joint" / "axis" value or null, params = the other
  keys; dur_s 0 = until the end of the run.
- detected: every detection of the run in time order, from each detector's own record:
  DIR/faults_wbc.jsonl (the WBC), DIR/faults_joint.jsonl (the joint-board process), the
  emulator's "fault {json}" stdout lines (dead peers). `injected` is the index of the
  scripted fault it answers (same or compatible kind, same target, started before it), or
  null. latency_ms: from the matched fault's onset to the detection, in simulated time; the
  onset is t_s, except for a supply ramp, whose onset is the time the scripted pressure
  crosses the WBC's 18 MPa threshold. Unmatched detections keep the detector's own estimate
  (e.g. a silent board: from its first missing frame); events that are not a detection
  (board_recovered, supply_ok) have null.
- nan_blocked: non-finite values replaced before a valve write (joint firmware) and before a
  CAN encode (WBC commands + joint state frames), from the images' exit lines.
- records_lost: WBC flight-recorder records missing from wbc.rec: the WBC ticks the emulator
  saw acknowledged (its "done" line), less the ticks a scripted overrun missed, less the
  records in the file. A WBC killed by SIGKILL loses the tail of its recorder's ring (not yet
  written by its writer thread): counted here, never hidden; a normal stop loses none.
"""
import functools
import json
import os
import re

HERE = os.path.dirname(os.path.abspath(__file__))

SUPPLY_NOMINAL_MPA = 21.0
SUPPLY_LOW_MPA = 18.0  # WBC_BOARD_SUPPLY_LOW_PA (firmware/wbc_board/wbc_board.h)
TARGET_KEYS = ("bus", "joint", "axis")
NOT_DETECTIONS = ("board_recovered", "supply_ok", "cmd_restored")
CAN_KINDS = ("can_loss", "can_corrupt", "can_duplicate", "can_reorder", "can_delay", "bus_off")
SENSOR_BOARD_KINDS = ("encoder_stuck", "encoder_spike", "loadcell_saturate", "loadcell_offset",
                      "loadcell_nan", "valve_null_shift", "valve_stuck", "leakage")
#: detected kind -> injected kinds it can answer
COMPATIBLE = {
    "board_silent": ("board_dead", "board_silent", "joint_fw_die", "board_babble") + CAN_KINDS,
    "board_fault": ("wbc_overrun", "board_dead", "board_babble", "supply_drop")
    + CAN_KINDS + SENSOR_BOARD_KINDS,
    "board_recovered": ("board_silent", "wbc_overrun", "board_babble") + CAN_KINDS,
    "peer_dead": ("wbc_die", "joint_fw_die"),
    "wbc_overrun": ("wbc_overrun",),
    "supply_low": ("supply_drop",),
    "supply_ok": ("supply_drop",),
    "too_many_faults": ("joint_fw_die", "bus_off", "wbc_overrun", "supply_drop") + CAN_KINDS,
    "nan_valve": ("loadcell_nan", "imu_dropout", "encoder_spike"),
    "nan_can": ("loadcell_nan", "imu_dropout", "encoder_spike"),
    "cmd_rejected": ("cmd_flood", "cmd_stale", "cmd_replay", "cmd_range_edge"),
    "wbc_step_failed": ("imu_dropout", "accel_saturate", "gyro_bias", "encoder_spike",
                        "loadcell_nan"),
    "imu_fault": ("imu_dropout", "gyro_bias", "accel_saturate"),
    # issue 21: a board's own 3 ms command watchdog (cb_joint_fw, faults_joint.jsonl)
    "cmd_timeout": ("wbc_die", "wbc_overrun", "board_silent", "board_dead", "board_babble",
                    "supply_drop") + CAN_KINDS,
    "cmd_restored": ("wbc_die", "wbc_overrun", "board_silent", "board_babble") + CAN_KINDS,
}
PEER_OF = {"wbc_die": "wbc firmware", "joint_fw_die": "joint firmware"}


def injected_list(s):
    out = []
    for f in s.get("faults", []):
        target = next((f[k] for k in TARGET_KEYS if k in f), None)
        params = {k: v for k, v in f.items() if k not in ("kind", "t_s", "dur_s") + TARGET_KEYS}
        out.append({"kind": f.get("kind"), "t_s": float(f.get("t_s", 0.0)),
                    "dur_s": float(f.get("dur_s", 0.0) or 0.0), "target": target,
                    "params": params})
    return out


@functools.lru_cache(maxsize=None)
def _bus_of(joint_name):
    from cbtools.can import cb_can_layout
    try:
        from cbtools.hil import metrics
        j = metrics.joint_index(joint_name)
    except (ValueError, ImportError):
        return None
    for b, joints in enumerate(cb_can_layout.BUS_JOINTS):
        if j in joints:
            return cb_can_layout.BUSES[b]
    return None


def _target_matches(det, inj):
    t = inj["target"]
    kind = inj["kind"]
    if det["kind"] == "imu_fault":  # one IMU: any axis of a gyro bias
        return True
    if kind in PEER_OF:
        return det["kind"] != "peer_dead" or det["target"] == PEER_OF[kind]
    if t is None:
        return True
    if inj["kind"] in CAN_KINDS:
        return det["kind"] == "too_many_faults" or _bus_of(det["target"]) == t
    return det["target"] == t


def onset_s(inj):
    """When the fault becomes detectable by its threshold (see the module doc)."""
    if inj["kind"] == "supply_drop":
        to = float(inj["params"].get("to_MPa", 10.0))
        ramp = float(inj["params"].get("ramp_s", 0.0))
        if ramp > 0 and to < SUPPLY_LOW_MPA:
            return inj["t_s"] + ramp * (SUPPLY_NOMINAL_MPA - SUPPLY_LOW_MPA) / (
                SUPPLY_NOMINAL_MPA - to)
    return inj["t_s"]


def match(det, injected, slack_s=1e-6):
    """Index of the scripted fault a detection answers (latest compatible onset before it)."""
    best, best_t = None, None
    for i, inj in enumerate(injected):
        if inj["kind"] not in COMPATIBLE.get(det["kind"], ()):
            continue
        if inj["t_s"] > det["t_s"] + slack_s or not _target_matches(det, inj):
            continue
        end = inj["t_s"] + inj["dur_s"] if inj["dur_s"] > 0 else float("inf")
        if det["t_s"] > end + 1.0 and det["kind"] not in NOT_DETECTIONS:
            continue
        if best_t is None or inj["t_s"] > best_t:
            best, best_t = i, inj["t_s"]
    return best


def _read_jsonl(path):
    out = []
    if os.path.exists(path):
        with open(path) as f:
            for line in f:
                line = line.strip()
                if line:
                    try:
                        out.append(json.loads(line))
                    except json.JSONDecodeError:
                        pass  # a line cut by a SIGKILL mid-write (cannot happen: one write)
    return out


def detected_list(run_dir, emu_faults, injected):
    raw = (_read_jsonl(os.path.join(run_dir, "faults_wbc.jsonl"))
           + _read_jsonl(os.path.join(run_dir, "faults_joint.jsonl")) + list(emu_faults))
    raw.sort(key=lambda d: (d["t_s"], d.get("source", "")))
    out = []
    for d in raw:
        e = {k: d.get(k) for k in ("t_s", "source", "kind", "target", "reaction", "latency_ms")}
        idx = match(e, injected)
        e["injected"] = idx
        if e["kind"] in NOT_DETECTIONS:
            e["latency_ms"] = None
        elif idx is not None:
            e["latency_ms"] = round(1000.0 * (e["t_s"] - onset_s(injected[idx])), 3)
        out.append(e)
    return out


def _log_int(path, pattern):
    try:
        m = re.search(pattern, open(path).read())
    except OSError:
        return 0
    return int(m.group(1)) if m else 0


def rec_count(run_dir):
    """Complete records in wbc.rec (u32 length + payload each; a cut last one not counted)."""
    from cbtools.hil import records
    return records.count(run_dir)


def records_lost(run_dir, done_line, injected):
    m = re.search(r"wbc_ticks=(\d+)", done_line or "")
    if not m:
        return None  # the emulator did not finish: nothing to count against
    acked = int(m.group(1))
    died = re.search(r"t=([\d.]+) s scripted fault wbc_die", open(os.path.join(
        run_dir, "cb_wbc_fw.log")).read()) if os.path.exists(os.path.join(run_dir,
                                                                            "cb_wbc_fw.log")) else None
    t_end = float(died.group(1)) if died else float("inf")
    missed = 0
    for inj in injected:
        if inj["kind"] == "wbc_overrun" and inj["t_s"] < t_end:
            ticks = int(round(float(inj["params"].get("ticks", 1))))
            missed += max(0, ticks - 1)
    return max(0, acked - missed - rec_count(run_dir))


def block(s, run_dir, emu_faults, done_line, duration_s):
    injected = injected_list(s)
    j_log = os.path.join(run_dir, "cb_joint_fw.log")
    w_log = os.path.join(run_dir, "cb_wbc_fw.log")
    return {
        "injected": injected,
        "detected": detected_list(run_dir, emu_faults, injected),
        "nan_blocked": {
            "valve": _log_int(j_log, r"nan_blocked valve=(\d+)"),
            "can": _log_int(j_log, r"nan_blocked valve=\d+ can=(\d+)")
            + _log_int(w_log, r"nan_blocked can=(\d+)"),
        },
        "records_lost": records_lost(run_dir, done_line, injected),
    }
