"""Module parameters, declared once (issue 23 item 6, docs/parameters.md).

Each module's defaults, ranges and units are rows of one X-macro table in firmware/, which the
C code includes directly (no generated C, so the bare-metal images build from the tree as it
is). This module reads the same rows for the scenario validation (cbtools.hil.scenario) and
writes the docs' parameter tables (``python -m cbtools.params --docs``; ``--check`` in
``make lint`` fails when a table in docs/ is stale). tests/tools/test_params.py checks the
reading against the compiled defaults and ranges (build/rel/bin/cb_param_table).

A row is one line ``MACRO(arg, arg, ...)``; numbers are C literals (``40.0f``, ``1e-4``),
strings C strings without escapes. A line the reader cannot parse is an error, not a skip.
"""
import os
import re
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))

#: table -> (file, {macro: column names})
TABLES = {
    "posbal": ("firmware/wbc/posbal_params.def",
               {"POSBAL_PARAM": ("field", "default", "lo", "hi", "unit", "scenario", "note")}),
    "wbc": ("firmware/wbc/wbc_params.def",
            {"WBC_PARAM": ("field", "default", "unit", "note"),
             "WBC_CLASS_DAMPING": ("cls", "damping", "note")}),
    "jctl": ("firmware/joint/jctl_params.def",
             {"JCTL_PARAM": ("field", "default", "lo", "hi", "unit", "note"),
              "JCTL_PARAM_DERIVED": ("field", "lo", "hi", "unit", "note"),
              "JCTL_CLASS_GAINS": ("cls", "bore_mm", "kp", "kd", "safe_kd")}),
    "comest": ("firmware/wbc/wbc_comest_params.def",
               {"COMEST_PARAM": ("field", "default", "lo", "hi", "lo_open", "hi_open", "unit",
                                 "note")}),
    "cmd_limits": ("firmware/command/cmd_limits.def",
                   {"CMD_LIMIT": ("field", "default", "unit", "note")}),
}

_NUM = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?[fF]?$")
_ROW = re.compile(r"^([A-Z_]+)\((.*)\)\s*$")


class ParamError(ValueError):
    pass


def _split(args, where):
    """Top-level comma split of a macro's arguments; C strings kept whole."""
    out, cur, in_str = [], "", False
    for ch in args:
        if ch == '"':
            in_str = not in_str
        if ch == "," and not in_str:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    if in_str:
        raise ParamError(f"{where}: unterminated string")
    out.append(cur.strip())
    return out


def _value(tok, where):
    if tok.startswith('"') and tok.endswith('"'):
        if "\\" in tok:
            raise ParamError(f"{where}: escapes are not allowed in a note ({tok})")
        return tok[1:-1]
    if tok == "INFINITY":
        return float("inf")
    if _NUM.match(tok):
        t = tok.rstrip("fF")
        return float(t) if any(c in t for c in ".eE") else int(t)
    if re.match(r"^[A-Za-z_][A-Za-z0-9_.]*$", tok):
        return tok  # a field or class name
    raise ParamError(f"{where}: {tok!r} is not a literal (a computed default stays in the .c)")


def read(name):
    """The rows of one table: {macro: [row dict, ...]} in file order."""
    rel, macros = TABLES[name]
    path = os.path.join(ROOT, rel)
    rows = {m: [] for m in macros}
    depth = 0
    with open(path) as f:
        for n, line in enumerate(f, 1):
            s = line.strip()
            where = f"{rel}:{n}"
            if s.startswith(("#if", "#ifndef")):
                depth += 1
                continue
            if s.startswith("#endif"):
                depth -= 1
                continue
            if depth or not s or s.startswith(("/*", "*", "#")):
                continue
            m = _ROW.match(s)
            if not m or m.group(1) not in macros:
                raise ParamError(f"{where}: not a row of {sorted(macros)}: {s[:60]}")
            cols = macros[m.group(1)]
            vals = [_value(t, where) for t in _split(m.group(2), where)]
            if len(vals) != len(cols):
                raise ParamError(f"{where}: {len(vals)} columns, {m.group(1)} has {len(cols)}")
            rows[m.group(1)].append(dict(zip(cols, vals)))
    return rows


def scenario_keys(name):
    """{field: row} of the rows a scenario section may set (posbal: the scenario column)."""
    rows = read(name)
    if name == "posbal":
        return {r["field"]: r for r in rows["POSBAL_PARAM"] if r["scenario"]}
    if name == "comest":  # every row
        return {r["field"]: r for r in rows["COMEST_PARAM"]}
    raise KeyError(name)


def in_range(r, x):
    """x inside row r's range: [lo, hi] (posbal, jctl), or open at the ends COMEST_PARAM marks."""
    lo_ok = x > r["lo"] if r.get("lo_open") else x >= r["lo"]
    hi_ok = x < r["hi"] if r.get("hi_open") else x <= r["hi"]
    return lo_ok and hi_ok


def range_text(r):
    """'[0, 0.5)' style, with inf as 'inf'."""
    return (("(" if r.get("lo_open") else "[") + f"{r['lo']:g}, {r['hi']:g}" +
            (")" if r.get("hi_open") else "]"))


def limits():
    """cmd_limits_t defaults: {field: value}."""
    return {r["field"]: r["default"] for r in read("cmd_limits")["CMD_LIMIT"]}


# ---- the docs' tables ------------------------------------------------------------------------
def _g(x):
    return f"{x:g}" if isinstance(x, (int, float)) else str(x)


def _table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in rows]
    return out


def doc_table(name):
    """Markdown lines of one table (docs/parameters.md and the modules' docs)."""
    t = read(name)
    src = TABLES[name][0]
    if name == "posbal":
        rows = [(f"`{r['field']}`", _g(r["default"]), f"{_g(r['lo'])} .. {_g(r['hi'])}",
                 r["unit"], "yes" if r["scenario"] else "", r["note"])
                for r in t["POSBAL_PARAM"]]
        body = _table(("parameter", "default", "range", "unit", "scenario key", "note"), rows)
    elif name == "wbc":
        rows = [(f"`{r['field']}`", _g(r["default"]), r["unit"], r["note"]) for r in t["WBC_PARAM"]]
        rows += [(f"`damping_Nm_s_rad` ({r['cls'].lower()})", _g(r["damping"]), "N m s/rad",
                  r["note"]) for r in t["WBC_CLASS_DAMPING"]]
        body = _table(("parameter", "default", "unit", "source / reason"), rows)
    elif name == "jctl":
        rows = [(f"`{r['field']}`", _g(r["default"]), f"{_g(r['lo'])} .. {_g(r['hi'])}",
                 r["unit"], r["note"]) for r in t["JCTL_PARAM"]]
        rows += [(f"`{r['field']}`", "computed", f"{_g(r['lo'])} .. {_g(r['hi'])}", r["unit"],
                  r["note"]) for r in t["JCTL_PARAM_DERIVED"]]
        body = _table(("parameter", "default", "range", "unit", "note"), rows)
        body += ["", "Position gains by actuator class (joint space at mid range):", ""]
        body += _table(("class", "bore (mm)", "`pos_kp_Nm_rad`", "`pos_kd_Nms_rad`",
                        "`safe_kd_Nms_rad`"),
                       [(r["cls"], r["bore_mm"], _g(r["kp"]), _g(r["kd"]), _g(r["safe_kd"]))
                        for r in t["JCTL_CLASS_GAINS"]])
    elif name == "comest":
        rows = [(f"`{r['field']}`", _g(r["default"]), range_text(r), r["unit"], r["note"])
                for r in t["COMEST_PARAM"]]
        body = _table(("parameter", "default", "range", "unit", "note"), rows)
    else:
        rows = [(f"`{r['field']}`", _g(r["default"]), r["unit"], r["note"])
                for r in t["CMD_LIMIT"]]
        body = _table(("limit", "default", "unit", "what"), rows)
    return [f"Generated from `{src}` by `python -m cbtools.params --docs` (do not edit here;",
            "edit the table and rerun; `make lint` fails when this is stale).", ""] + body


_BLOCK = re.compile(r"(<!-- BEGIN params (\w+) -->\n)(.*?)(<!-- END params \2 -->)", re.S)
DOCS = ("docs/parameters.md", "docs/wbc.md", "docs/joint.md", "docs/comparison.md")


def render(text):
    """text with every `<!-- BEGIN params NAME -->` block regenerated."""
    return _BLOCK.sub(lambda m: m.group(1) + "\n".join(doc_table(m.group(2))) + "\n" +
                      m.group(4), text)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv not in (["--docs"], ["--check"]):
        print("usage: python -m cbtools.params --docs | --check", file=sys.stderr)
        return 2
    stale = []
    for rel in DOCS:
        p = os.path.join(ROOT, rel)
        if not os.path.exists(p):
            continue
        old = open(p).read()
        new = render(old)
        if new != old:
            if argv == ["--docs"]:
                open(p, "w").write(new)
                print(f"wrote {rel}")
            else:
                stale.append(rel)
    if stale:
        print("stale parameter tables in " + ", ".join(stale) +
              ": run `.venv/bin/python -m cbtools.params --docs`", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
