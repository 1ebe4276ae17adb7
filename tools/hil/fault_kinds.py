"""The `faults` list of a scenario (docs/scenarios.md, docs/faults.md): its schema, read from
the one table the firmware uses, firmware/port/hil/cb_fault_plan.c (s_kinds: name, layer,
target, parameters with default and range), so the Python validation and the C parser
(cb_fault_plan_parse) accept and reject the same entries. tests/tools/test_fault_schema.py
checks this reading against the compiled table (build/rel/bin/cb_fault_table)."""
import math
import os
import re

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
C_TABLE = os.path.join(ROOT, "firmware", "port", "hil", "cb_fault_plan.c")
MODEL_C = os.path.join(ROOT, "build", "gen", "cb_model.c")

LAYERS = {"L_CAN": "can", "L_SEN": "sensor", "L_HYD": "hydraulic", "L_CPU": "compute",
          "L_OPR": "operator"}
TARGETS = {"T_NO": None, "T_BUS": "bus", "T_JNT": "joint", "T_AX": "axis"}
BUSES = ("r_leg", "l_leg", "torso_neck", "r_arm", "l_arm")  # cb_can_bus_name() order
AXES = ("x", "y", "z")
#: t_s and dur_s bounds of every entry (cb_fault_plan.c parse_one)
TIME_RANGE = (0.0, 3600.0)
MAX_FAULTS = 32  # CB_FAULT_MAX

_ENTRY = re.compile(r'\[CB_FAULT_(\w+)\]\s*=\s*\{"(\w+)",\s*(L_\w+),\s*(T_\w+),\s*(\d+),\s*'
                    r'\{([^}]*)\},\s*\{([^}]*)\},\s*\{([^}]*)\},\s*\{([^}]*)\}\}')


def _nums(text, n):
    return [float(x) for x in text.split(",")][:n] if n else []


def read_kinds(path=C_TABLE):
    """{name: {"layer", "target", "params": [(key, default, lo, hi)]}} from the C table."""
    with open(path) as f:
        src = f.read()
    body = src[src.index("s_kinds[CB_FAULT_N_KINDS]"):]
    body = body[:body.index("};")]
    kinds = {}
    for m in _ENTRY.finditer(body):
        _, name, layer, target, n, keys, defs, los, his = m.groups()
        n = int(n)
        names = [k.strip().strip('"') for k in keys.split(",")][:n] if n else []
        kinds[name] = {"layer": LAYERS[layer], "target": TARGETS[target],
                       "params": list(zip(names, _nums(defs, n), _nums(los, n), _nums(his, n)))}
    return kinds


KINDS = read_kinds()


def joint_names(path=MODEL_C):
    """cb_joints[].name in firmware order (build/gen/cb_model.c)."""
    names = []
    with open(path) as f:
        src = f.read()
    block = src[src.index("cb_joints["):]
    block = block[:block.index("};")]
    for m in re.finditer(r'^\s*\{"(\w+)",', block, re.M):
        names.append(m.group(1))
    return names


def _number(v):
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def validate(faults, where="faults", joints=None):
    """Raises ValueError naming the entry and the key (the C parser's wording) on the first
    bad field; returns the list of entries with defaults filled in."""
    if not isinstance(faults, list):
        raise ValueError(f"{where}: must be a list")
    if len(faults) > MAX_FAULTS:
        raise ValueError(f"{where}: more than {MAX_FAULTS} faults")
    targets = {"bus": BUSES, "axis": AXES}
    out = []
    for i, e in enumerate(faults):
        w = f"{where}[{i}]"
        if not isinstance(e, dict):
            raise ValueError(f"{w}: not an object")
        kind = e.get("kind")
        if not isinstance(kind, str):
            raise ValueError(f"{w}: 'kind' missing or not a string")
        if kind not in KINDS:
            raise ValueError(f"{w}: unknown kind '{kind}' (known: {', '.join(KINDS)})")
        ki = KINDS[kind]
        w = f"{w} ({kind})"
        tkey = ki["target"]
        params = {p[0]: p for p in ki["params"]}
        full = {"kind": kind, "dur_s": 0.0, **{p[0]: p[1] for p in ki["params"]}}
        for key, v in e.items():
            if key in ("kind", "note"):
                continue
            if tkey is not None and key == tkey:
                if tkey == "joint" and joints is None:
                    joints = joint_names()
                known = joints if tkey == "joint" else targets[tkey]
                if not isinstance(v, str) or v not in known:
                    raise ValueError(f"{w}: unknown {tkey} {v!r} (known: {', '.join(known)})")
                full[key] = v
                continue
            if key in ("t_s", "dur_s"):
                lo, hi = TIME_RANGE
            elif key in params:
                lo, hi = params[key][2], params[key][3]
            else:
                raise ValueError(f"{w}: unknown key '{key}'")
            if not _number(v):
                raise ValueError(f"{w}: '{key}' must be a number")
            if not lo <= v <= hi:
                raise ValueError(f"{w}: '{key}' = {v:g} outside [{lo:g}, {hi:g}]")
            full[key] = float(v)
        if "t_s" not in e:
            raise ValueError(f"{w}: 't_s' missing")
        if tkey is not None and tkey not in e:
            raise ValueError(f"{w}: '{tkey}' missing")
        out.append(full)
    dies = [i for i, e in enumerate(out) if e["kind"] == "wbc_die"]
    restart = [i for i in dies if out[i]["restart_after_s"] > 0]
    if restart and len(dies) > 1:  # cb_fault_plan.c check_restarts
        raise ValueError(f"{where}[{restart[0]}] (wbc_die): 'restart_after_s' needs it to be the "
                         f"only wbc_die ({len(dies)} found)")
    return out


def wbc_restart_s(faults):
    """The simulated time a restarted WBC takes the robot back (wbc_die's t_s +
    restart_after_s, issue 21), or None."""
    for e in faults or []:
        if e.get("kind") == "wbc_die" and e.get("restart_after_s", 0) > 0:
            return float(e["t_s"]) + float(e["restart_after_s"])
    return None
