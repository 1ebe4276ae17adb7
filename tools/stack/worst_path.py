#!/usr/bin/env python3
"""Worst stack path of a firmware image from gcc's -fstack-usage / -fcallgraph-info=su files
(docs/performance.md "Stack").

    tools/stack/worst_path.py --image NAME --ci-dir DIR [--ci-dir DIR ...] [--root FN ...]
                              [--frame-max BYTES] [--path-max BYTES]

Reads every *.ci under the given object directories (one image's objects: the call graph of
each translation unit, with the frame of each function from -fstack-usage), and walks the
graph with tools/mcu/check_image.py's walker (the same one the bare-metal images are checked
with): the worst path from each root is the sum of the frames along its deepest call chain.
Roots: the given functions (the image's entry points), or, without --root, every function no
other function of the image calls. A function outside the graph (libc / libm) is charged
check_image.LIB_FRAME bytes and marked "(lib)"; recursion, indirect calls and unbounded dynamic
frames are listed as problems and fail the check (none today).

Prints the largest frames and the worst path; exits 1 if a frame exceeds --frame-max, the
worst path exceeds --path-max or there is a problem.
"""
import argparse
import glob
import os
import re
import sys

from cbtools.mcu import check_image


def call_graph(objdir):
    """check_image.call_graph, also reading frames gcc qualifies "dynamic,bounded" (a frame
    with a bounded dynamic part, e.g. realignment; its figure is the bound), which that
    parser's pattern does not match (they would be charged as library functions)."""
    frame, edges, kind = {}, {}, {}
    for ci in glob.glob(os.path.join(objdir, "**", "*.ci"), recursive=True):
        for line in open(ci):
            m = re.match(r'node: \{ title: "([^"]+)" label: "([^"]*)"', line)
            if m:
                s = re.search(r"(\d+) bytes \(([\w,]+)\)", m.group(2))
                if s:
                    frame[m.group(1)] = int(s.group(1))
                    kind[m.group(1)] = "bounded" if s.group(2) == "dynamic,bounded" else s.group(2)
                continue
            m = re.match(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', line)
            if m:
                edges.setdefault(m.group(1), set()).add(m.group(2))
    return frame, edges, kind


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--image", required=True)
    ap.add_argument("--ci-dir", action="append", required=True)
    ap.add_argument("--root", action="append", default=[])
    ap.add_argument("--frame-max", type=int, default=0)
    ap.add_argument("--path-max", type=int, default=0)
    ap.add_argument("--top", type=int, default=3, help="largest frames listed")
    ap.add_argument("--indirect", action="append", default=[], metavar="CALLER=TARGET[,TARGET]",
                    help="the functions an indirect call in CALLER can reach (e.g. the handler "
                         "an app registers); a target outside the image's objects is charged "
                         "as a library call")
    a = ap.parse_args(argv)

    frame, edges, kind = {}, {}, {}
    for d in a.ci_dir:
        f, e, k = call_graph(d)
        frame.update(f)
        kind.update(k)
        for src, dst in e.items():
            edges.setdefault(src, set()).update(dst)
    for spec in a.indirect:
        caller, _, targets = spec.partition("=")
        if "__indirect_call" not in edges.get(caller, set()):
            print(f"{a.image}: --indirect {spec}: {caller} makes no indirect call (stale option?)",
                  file=sys.stderr)
            return 1
        edges[caller].discard("__indirect_call")
        edges[caller].update(t for t in targets.split(",") if t)
    if not frame:
        print(f"{a.image}: no .ci files under {', '.join(a.ci_dir)} (built without "
              "-fcallgraph-info=su?)", file=sys.stderr)
        return 1
    called = {c for cs in edges.values() for c in cs}
    roots = a.root or sorted(fn for fn in frame if fn not in called)
    problems = []
    worst = (0, [], None)
    for r in roots:
        if r not in frame:
            problems.append(f"root {r} is not in the call graph")
            continue
        d, p = check_image.worst_path(r, frame, edges, kind, problems)
        if d > worst[0]:
            worst = (d, p, r)
    total, path, root = worst
    big = sorted(frame.items(), key=lambda kv: -kv[1])[:a.top]
    print(f"{a.image}: {len(frame)} functions, largest frames: "
          + ", ".join(f"{fn} {n} B ({kind.get(fn)})" for fn, n in big))
    chain = " -> ".join(f"{fn} {frame.get(fn, check_image.LIB_FRAME)}" for fn in path)
    print(f"{a.image}: worst path {total} B from {root}: {chain}")
    fail = sorted(set(problems))
    if a.frame_max and big and big[0][1] > a.frame_max:
        fail.append(f"frame {big[0][0]} {big[0][1]} B > {a.frame_max} B")
    if a.path_max and total > a.path_max:
        fail.append(f"worst path {total} B > {a.path_max} B")
    for f in fail:
        print(f"{a.image}: FAIL: {f}", file=sys.stderr)
    if not fail:
        print(f"{a.image}: within budget (frame <= {a.frame_max or '-'} B, "
              f"path <= {a.path_max or '-'} B)")
    return 1 if fail else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
