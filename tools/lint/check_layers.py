#!/usr/bin/env python3
"""Layering check of the C tree (`make lint`), in the manner of Chromium's checkdeps.

tools/lint/layers.txt says, per folder, which folders its files may include. For every
`#include "..."` of a C file under a listed folder, the included file is found the way the
compiler finds it (the including file's folder, then the include roots of the Makefile); its
folder must be the file's own layer or one the layer may include. The longest listed prefix
is a path's layer. Files outside every listed folder (tests/, tools/) are not checked.

    tools/lint/check_layers.py [--root DIR] [--layers FILE] [FILE ...]

Exit 0 when every include keeps the layering, 1 with one line per crossing otherwise.
"""
import argparse
import os
import re
import sys

ROOTS = ["build/gen", "firmware", "firmware/common", "hil", "tests", "hil/sim", "hil/apps",
         "hil/hydraulics"]
INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"', re.M)
# generated headers (build/gen), known by name when the tree is not built
GENERATED = re.compile(r"^(cb_model\.h|cb_linkage_poly\.h|cb_can_layout\.h|lcm/.*)$")


def read_layers(path):
    """{layer: set(allowed layers)} from 'LAYER: ALLOWED ...' lines."""
    rules = {}
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            if ":" not in line:
                raise SystemExit(f"{path}:{n}: expected 'folder: allowed folders ...'")
            layer, allowed = line.split(":", 1)
            rules[layer.strip().rstrip("/")] = set(a.rstrip("/") for a in allowed.split())
    return rules


def layer_of(rel, rules):
    best = None
    for layer in rules:
        if rel == layer or rel.startswith(layer + "/"):
            if best is None or len(layer) > len(best):
                best = layer
    return best


def resolve(root, src_rel, inc):
    """Repository-relative path of an include, 'build/gen/...' for generated ones, or None."""
    here = os.path.dirname(src_rel)
    for base in [here] + ROOTS:
        cand = os.path.normpath(os.path.join(base, inc))
        if os.path.isfile(os.path.join(root, cand)):
            return cand
    if GENERATED.match(inc):
        return "build/gen/" + inc
    return None


def sources(root, rules):
    for layer in sorted(rules):
        top = os.path.join(root, layer)
        if layer.startswith("build/") or not os.path.isdir(top):
            continue
        for d, _, files in os.walk(top):
            for f in sorted(files):
                if f.endswith((".c", ".h")):
                    yield os.path.relpath(os.path.join(d, f), root)


def check(root, rules, files):
    bad = []
    for rel in files:
        mine = layer_of(rel, rules)
        if mine is None:
            continue
        with open(os.path.join(root, rel), errors="replace") as f:
            text = f.read()
        for m in INCLUDE.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            tgt = resolve(root, rel, m.group(1))
            if tgt is None:
                bad.append(f"{rel}:{line}: include \"{m.group(1)}\" not found in the include roots")
                continue
            theirs = layer_of(tgt, rules)
            if theirs is None or theirs == mine or theirs in rules[mine]:
                continue
            bad.append(f"{rel}:{line}: {mine} may not include {theirs} "
                       f"(\"{m.group(1)}\"; tools/lint/layers.txt: {mine}: "
                       f"{' '.join(sorted(rules[mine])) or '(nothing)'})")
    return bad


def main(argv=None):
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=os.path.normpath(os.path.join(here, "..", "..")))
    ap.add_argument("--layers", default=os.path.join(here, "layers.txt"))
    ap.add_argument("files", nargs="*", help="repository-relative files (default: every layer)")
    a = ap.parse_args(argv)
    rules = read_layers(a.layers)
    for layer, allowed in rules.items():
        for x in allowed:
            if x not in rules:
                raise SystemExit(f"{a.layers}: {layer} may include '{x}', which is no layer")
    files = a.files or list(sources(a.root, rules))
    bad = check(a.root, rules, files)
    for b in bad:
        print(f"check-layers: {b}", file=sys.stderr)
    if bad:
        print(f"check-layers: {len(bad)} include(s) break the layering", file=sys.stderr)
        return 1
    print(f"check-layers: {len(files)} files, {len(rules)} layers: every include keeps the layering")
    return 0


if __name__ == "__main__":
    sys.exit(main())
