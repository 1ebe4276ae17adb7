"""Scenario files (hil/scenarios/*.json): load, validate, list. Format: docs/scenarios.md."""
import json
import math
import os

from cbtools import params as _params
from cbtools.hil import fault_kinds as _faults

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCENARIO_DIR = os.path.join(ROOT, "hil", "scenarios")

MODES = ("IDLE", "GCOMP_HUNG", "GCOMP", "BALANCE")
REQUIRED = ("name", "paper", "description", "duration_s", "short_duration_s", "mount",
            "commands", "pass")


class ScenarioError(ValueError):
    pass


def _finite(x, where):
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise ScenarioError(f"{where}: expected a finite number, got {x!r}")
    return float(x)


def _vec(v, n, where):
    if not isinstance(v, list) or len(v) != n:
        raise ScenarioError(f"{where}: expected a list of {n} numbers, got {v!r}")
    return [_finite(x, where) for x in v]


def validate(s, path="<scenario>"):
    for k in REQUIRED:
        if k not in s:
            raise ScenarioError(f"{path}: missing key '{k}'")
    if s["mount"] not in ("ground", "hung"):
        raise ScenarioError(f"{path}: mount must be 'ground' or 'hung', got {s['mount']!r}")
    dur = _finite(s["duration_s"], f"{path}: duration_s")
    short = _finite(s["short_duration_s"], f"{path}: short_duration_s")
    if not (0 < short <= dur <= 600):
        raise ScenarioError(f"{path}: need 0 < short_duration_s <= duration_s <= 600")
    last = -1.0
    for i, c in enumerate(s["commands"]):
        t = _finite(c.get("t_s"), f"{path}: commands[{i}].t_s")
        if t < last:
            raise ScenarioError(f"{path}: commands must be in time order (commands[{i}])")
        last = t
        if "mode" in c and c["mode"] not in MODES:
            raise ScenarioError(f"{path}: commands[{i}].mode {c['mode']!r} not in {MODES}")
        if "com_offset_m" in c:
            _vec(c["com_offset_m"], 3, f"{path}: commands[{i}].com_offset_m")
    for i, p in enumerate(s.get("pushes", [])):
        where = f"{path}: pushes[{i}]"
        for k in ("link", "t_s", "duration_s", "force_N"):
            if k not in p:
                raise ScenarioError(f"{where}: missing '{k}'")
        _finite(p["t_s"], where + ".t_s")
        if _finite(p["duration_s"], where + ".duration_s") <= 0:
            raise ScenarioError(f"{where}.duration_s must be > 0")
        _vec(p["force_N"], 3, where + ".force_N")
        _vec(p.get("point_m", [0, 0, 0]), 3, where + ".point_m")
        if p.get("profile", "half_sine") not in ("step", "half_sine"):
            raise ScenarioError(f"{where}.profile must be 'step' or 'half_sine'")
    if s.get("sim", "ode") not in ("ode", "mujoco"):
        raise ScenarioError(f"{path}: sim must be 'ode' or 'mujoco' (the emulator's physics "
                            f"engine, docs/cross_sim.md), got {s['sim']!r}")
    if s.get("controller", "compliant") not in ("compliant", "position"):
        raise ScenarioError(f"{path}: controller must be 'compliant' or 'position' (issue 14), "
                            f"got {s['controller']!r}")
    if "normal_weights" in s:
        w = _vec(s["normal_weights"], 8, f"{path}: normal_weights")
        if min(w) <= 0:
            raise ScenarioError(f"{path}: normal_weights must all be > 0")
    if "operator" in s:  # issue 21: the operator heartbeat (docs/faults.md "Stop policy")
        op = s["operator"]
        if not isinstance(op, dict) or set(op) - {"heartbeat_timeout_s"}:
            raise ScenarioError(f"{path}: operator: expected {{'heartbeat_timeout_s': T}}")
        t = _finite(op.get("heartbeat_timeout_s", 0.0), f"{path}: operator.heartbeat_timeout_s")
        if not (t == 0.0 or 0.05 <= t <= 10.0):
            raise ScenarioError(f"{path}: operator.heartbeat_timeout_s must be 0 (off) or "
                                f"0.05 .. 10 s, got {t}")
    if "cop_box_x_m" in s:  # §III-D: asymmetric desired-CoP travel in x
        lo, hi = _vec(s["cop_box_x_m"], 2, f"{path}: cop_box_x_m")
        if not (-1.0 < lo < 0.0 < hi < 1.0):
            raise ScenarioError(f"{path}: cop_box_x_m must be [min, max] with -1 < min < 0 < max < 1")
    if "orient_tasks" in s:
        _validate_orient_tasks(s["orient_tasks"], f"{path}: orient_tasks")
    if "model_error" in s:
        _validate_model_error(s["model_error"], f"{path}: model_error")
    if "com_estimator" in s:
        _validate_com_estimator(s["com_estimator"], f"{path}: com_estimator")
    if "posbal" in s:
        _validate_posbal(s["posbal"], f"{path}: posbal")
    if "gains" in s:
        _validate_gains(s["gains"], f"{path}: gains")
    if "imu_check" in s:  # issue 21: hil/operator/imuchk_app.c parses the same keys
        ic = s["imu_check"]
        if not isinstance(ic, dict) or set(ic) - {"enable", "rate_thr_deg_s", "log"}:
            raise ScenarioError(f"{path}: imu_check: expected an object with enable, "
                                f"rate_thr_deg_s, log")
        for k in ("enable", "log"):
            if k in ic and not isinstance(ic[k], bool):
                raise ScenarioError(f"{path}: imu_check.{k}: expected true or false")
        if "rate_thr_deg_s" in ic and not 0 < _finite(ic["rate_thr_deg_s"],
                                                      f"{path}: imu_check") <= 90:
            raise ScenarioError(f"{path}: imu_check.rate_thr_deg_s: expected (0, 90]")
    _validate_pass(s["pass"], f"{path}: pass")
    if "faults" in s:
        _validate_faults(s["faults"], f"{path}: faults")
        t_back = _faults.wbc_restart_s(s["faults"])
        if t_back is not None and t_back >= dur:
            raise ScenarioError(f"{path}: faults: the WBC restarts at {t_back:g} s (wbc_die t_s + "
                                f"restart_after_s), not before the end of the run "
                                f"(duration_s {dur:g})")
    return s


#: §III-C orientation task keys; hil/operator/operator_script.c parses the same ranges
ORIENT_KEYS = ("frame", "t_s", "kp_Nm_rad", "kd_Nm_s_rad", "step_rad", "step_t_s", "sine_axis",
               "sine_amplitude_rad", "sine_freq_hz", "sine_t_s", "sine_t_stop_s")
ORIENT_GAIN_MAX, ORIENT_RATE_MAX = 1000.0, 20.0  # WBC_ORIENT_GAIN_MAX, _RATE_MAX (wbc.h)


def _validate_orient_tasks(v, where):
    if not isinstance(v, list):
        raise ScenarioError(f"{where}: expected a list")
    seen = set()
    for i, o in enumerate(v):
        w = f"{where}[{i}]"
        if not isinstance(o, dict):
            raise ScenarioError(f"{w}: expected an object")
        for k in o:
            if k not in ORIENT_KEYS:
                raise ScenarioError(f"{w}.{k}: unknown key (known: {', '.join(ORIENT_KEYS)})")
        if o.get("frame") not in ("r_hand_point", "l_hand_point", "r_sole_center",
                                  "l_sole_center") or o["frame"] in seen:
            raise ScenarioError(f"{w}.frame: a task frame (r_hand_point, l_hand_point, "
                                f"r_sole_center, l_sole_center), once each")
        seen.add(o["frame"])
        for k in ("t_s", "kp_Nm_rad", "kd_Nm_s_rad"):
            if k not in o:
                raise ScenarioError(f"{w}: missing '{k}'")
        n = {k: _finite(o[k], f"{w}.{k}") for k in ORIENT_KEYS[1:] if k in o
             and k not in ("step_rad", "sine_axis")}
        t0 = n["t_s"]
        step = _vec(o.get("step_rad", [0, 0, 0]), 3, f"{w}.step_rad")
        axis = _vec(o.get("sine_axis", [0, 0, 1]), 3, f"{w}.sine_axis")
        amp, f = n.get("sine_amplitude_rad", 0.0), n.get("sine_freq_hz", 0.0)
        ts0, ts1 = n.get("sine_t_s", t0), n.get("sine_t_stop_s", 1e5)
        ok = (0 <= t0 <= 1e5 and 0 <= n["kp_Nm_rad"] <= ORIENT_GAIN_MAX
              and 0 <= n["kd_Nm_s_rad"] <= ORIENT_GAIN_MAX and t0 <= n.get("step_t_s", t0) <= 1e5
              and math.hypot(*step) <= 1.5 and 0.1 < math.hypot(*axis) < 10 and 0 <= amp <= 1
              and 0 <= f <= 100 and amp * 2 * math.pi * f <= ORIENT_RATE_MAX
              and t0 <= ts0 < ts1 <= 1e5)
        if not ok:
            raise ScenarioError(f"{w}: out of range (t_s in [0, 1e5], gains in [0, "
                                f"{ORIENT_GAIN_MAX:g}], |step_rad| <= 1.5, step_t_s >= t_s, "
                                f"sine_amplitude_rad in [0, 1], amplitude * 2 pi f <= "
                                f"{ORIENT_RATE_MAX:g} rad/s, t_s <= sine_t_s < sine_t_stop_s)")


#: model_error keys (docs/scenarios.md; hil/apps/scenario_cfg.c parses the same ranges)
MODEL_ERROR = {"mass_scale": (0.5, 2.0), "inertia_scale": (0.2, 5.0),
               "valve_bandwidth_scale": (0.1, 10.0), "supply_MPa": (1.0, 40.0)}


def _validate_model_error(e, where):
    if not isinstance(e, dict):
        raise ScenarioError(f"{where}: expected an object")
    for k, v in e.items():
        if k == "com_offset_m":
            if any(abs(x) > 0.2 for x in _vec(v, 3, f"{where}.{k}")):
                raise ScenarioError(f"{where}.{k}: each component within ±0.2 m, got {v!r}")
        elif k in MODEL_ERROR:
            lo, hi = MODEL_ERROR[k]
            if not lo <= _finite(v, f"{where}.{k}") <= hi:
                raise ScenarioError(f"{where}.{k}: must be in [{lo:g}, {hi:g}], got {v!r}")
        else:
            raise ScenarioError(f"{where}.{k}: unknown key (known: com_offset_m, "
                                f"{', '.join(MODEL_ERROR)})")


#: com_estimator numeric keys (issue 26, docs/scenarios.md): every row of the one table
#: firmware/wbc/wbc_comest_params.def (default, range with open or closed ends, unit), which
#: wbc_comest_config_valid() checks and hil/operator/comest_app.c parses; a key not given
#: keeps the firmware default
COM_ESTIMATOR = _params.scenario_keys("comest")
COM_ESTIMATOR_CHOICES = {"method": ("ls", "cop_integral"), "mass_source": ("pins", "dob")}


def _validate_com_estimator(e, where):
    """The `com_estimator` block: bools, choices, numbers in the table's ranges."""
    if not isinstance(e, dict):
        raise ScenarioError(f"{where}: expected an object")
    for k, v in e.items():
        if k in ("enable", "adapt_mass"):
            if not isinstance(v, bool):
                raise ScenarioError(f"{where}.{k}: expected true or false, got {v!r}")
        elif k in COM_ESTIMATOR_CHOICES:
            if v not in COM_ESTIMATOR_CHOICES[k]:
                raise ScenarioError(f"{where}.{k}: one of {COM_ESTIMATOR_CHOICES[k]}, got {v!r}")
        elif k in COM_ESTIMATOR:
            r = COM_ESTIMATOR[k]
            if not _params.in_range(r, _finite(v, f"{where}.{k}")):
                raise ScenarioError(f"{where}.{k}: must be in {_params.range_text(r)} "
                                    f"{r['unit']}, got {v!r} (firmware/wbc/"
                                    f"wbc_comest_params.def)")
        else:
            raise ScenarioError(f"{where}.{k}: unknown key (known: enable, adapt_mass, "
                                f"{', '.join(COM_ESTIMATOR_CHOICES)}, {', '.join(COM_ESTIMATOR)})")


def _validate_posbal(e, where):
    """The position-based baseline's section: the keys, ranges and units of the one table
    firmware/wbc/posbal_params.def (hil/operator/posbal_app.c reads the same rows)."""
    if not isinstance(e, dict):
        raise ScenarioError(f"{where}: expected an object")
    keys = _params.scenario_keys("posbal")
    for k, v in e.items():
        if k == "weighting":
            if v not in ("waist", "trunk"):
                raise ScenarioError(f"{where}.weighting: 'waist' or 'trunk', got {v!r}")
        elif k in keys:
            r = keys[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or \
                    not r["lo"] <= v <= r["hi"]:
                raise ScenarioError(f"{where}.{k}: expected a number in [{r['lo']:g}, "
                                    f"{r['hi']:g}] {r['unit']}, got {v!r} "
                                    f"(firmware/wbc/posbal_params.def)")
        else:
            raise ScenarioError(f"{where}.{k}: unknown key (known: weighting, "
                                f"{', '.join(keys)}; docs/parameters.md)")


#: "gains" keys (the CoM PD of (29), hil/operator/operator_script.c) -> their cmd_limits_t
#: maximum (firmware/command/cmd_limits.def; every command is checked against it, from 0)
GAIN_LIMITS = {"kp_com_xy_N_m": "kp_com_max_N_m", "kd_com_xy_N_s_m": "kd_com_max_N_s_m",
               "kp_com_z_N_m": "kp_com_max_N_m", "kd_com_z_N_s_m": "kd_com_max_N_s_m"}


def _validate_gains(g, where):
    if not isinstance(g, dict):
        raise ScenarioError(f"{where}: expected an object")
    lim = _params.limits()
    for k, v in g.items():
        if k not in GAIN_LIMITS:
            raise ScenarioError(f"{where}.{k}: unknown key (known: {', '.join(GAIN_LIMITS)})")
        hi = lim[GAIN_LIMITS[k]]
        if not 0.0 <= _finite(v, f"{where}.{k}") <= hi:
            raise ScenarioError(f"{where}.{k}: must be in [0, {hi:g}] (cmd_limits_t."
                                f"{GAIN_LIMITS[k]}, firmware/command/cmd_limits.def), got {v!r}")


def _validate_faults(fl, where):
    """The `faults` list, with the C parser's table and rules (tools/hil/fault_kinds.py)."""
    try:
        _faults.validate(fl, where)
    except ValueError as e:
        raise ScenarioError(str(e)) from None


#: pass-block keys (docs/scenarios.md): flags, and bounds that must be finite numbers >= 0
PASS_FLAGS = ("no_fall", "cop_leads_com", "foot_lifts_off", "ends_balanced",
              "segment_yields_first", "legs_stay_put")
PASS_BOUNDS = ("com_settle_m", "com_settle_s", "cop_margin_m", "cop_limit_m", "fz_sum_rel",
               "com_rms_m", "foot_rms_m", "com_over_support_m", "torso_rms_rad", "arm_moves_m",
               "drift_deg_s", "yield_threshold_m", "com_dev_max_m", "arm_joints_move_rad",
               "yaw_dev_max_rad", "base_tilt_rms_rad", "orient_rms_rad", "orient_settle_rad",
               "orient_settle_s")
QUALITY_BOUNDS = ("corner_fz_rms_N", "corner_fz_max_N", "cop_err_rms_m", "cop_err_max_m",
                  "com_est_rms_m", "com_est_max_m")
JOINT_CLASSES = ("leg", "torso", "arm", "neck")


def _bound(v, where):
    if _finite(v, where) < 0:
        raise ScenarioError(f"{where}: must be >= 0, got {v!r}")


def _validate_pass(p, where):
    if not isinstance(p, dict):
        raise ScenarioError(f"{where}: expected an object")
    for k, v in p.items():
        if k in PASS_FLAGS:
            if not isinstance(v, bool):
                raise ScenarioError(f"{where}.{k}: expected true or false, got {v!r}")
        elif k in PASS_BOUNDS:
            _bound(v, f"{where}.{k}")
        elif k == "com_settle_ref":
            if v not in ("desired", "rest"):
                raise ScenarioError(f"{where}.{k}: 'desired' (the CoM target, default) or 'rest' "
                                    f"(the true CoM before the push), got {v!r}")
        elif k == "quality":
            if not isinstance(v, dict):
                raise ScenarioError(f"{where}.quality: expected an object")
            for q, b in v.items():
                if q == "tau_rms_Nm":
                    if not isinstance(b, dict) or not b:
                        raise ScenarioError(f"{where}.quality.tau_rms_Nm: expected "
                                            f"{{class: bound}} with classes {JOINT_CLASSES}")
                    for cls, x in b.items():
                        if cls not in JOINT_CLASSES:
                            raise ScenarioError(f"{where}.quality.tau_rms_Nm.{cls}: unknown joint "
                                                f"class (known: {', '.join(JOINT_CLASSES)})")
                        _bound(x, f"{where}.quality.tau_rms_Nm.{cls}")
                elif q in QUALITY_BOUNDS:
                    _bound(b, f"{where}.quality.{q}")
                else:
                    raise ScenarioError(f"{where}.quality.{q}: unknown quality metric (known: "
                                        f"{', '.join(QUALITY_BOUNDS + ('tau_rms_Nm',))})")
        else:
            raise ScenarioError(f"{where}.{k}: unknown criterion (docs/scenarios.md lists them)")


def path_of(name):
    return os.path.join(SCENARIO_DIR, name + ".json")


def load(name):
    p = name if name.endswith(".json") else path_of(name)
    if not os.path.exists(p):
        raise ScenarioError(f"no scenario '{name}' (looked for {p}); `make hil list` lists them")
    with open(p) as f:
        try:
            s = json.load(f)
        except json.JSONDecodeError as e:
            raise ScenarioError(f"{p}: not valid JSON: {e}") from None
    return validate(s, p)


def all_names():
    return sorted(f[:-5] for f in os.listdir(SCENARIO_DIR) if f.endswith(".json"))
