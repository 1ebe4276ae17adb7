#!/usr/bin/env python3
"""No firmware function over MAX lines (`make lint`; issue 23).

A simple parser for this tree's clang-format style: a function definition's body opens with
a '{' alone in column 0 and closes with the next '}' alone in column 0; its signature is the
run of non-blank lines just above the '{'. Its length counts from the signature's first line
to the closing brace, comments and blank lines included (what a reader scrolls through).

    tools/lint/check_func_length.py [--max N] [--list K] [DIR ...]   (default: firmware)

Exit 0 if every function is within the limit, 1 with one line per longer function.
"""
import argparse
import os
import re
import sys

NAME = re.compile(r"([A-Za-z_]\w*)\s*\(")


def functions(path):
    """(name, first line, length) of every function definition in a C file."""
    with open(path, errors="replace") as f:
        lines = f.read().split("\n")
    out = []
    i = 0
    while i < len(lines):
        if lines[i] == "{":
            start = i - 1
            while start > 0 and lines[start - 1].strip() and not lines[start - 1].startswith(
                    ("}", "#", "/", " *", "*")) and not lines[start - 1].rstrip().endswith(";"):
                start -= 1
            sig = " ".join(lines[start:i])
            m = NAME.search(sig)
            end = i + 1
            while end < len(lines) and lines[end] != "}" and not lines[end].startswith("};"):
                end += 1
            if m and "=" not in sig.split("(")[0]:
                out.append((m.group(1), start + 1, end - start + 1))
            i = end
        i += 1
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max", type=int, default=150)
    ap.add_argument("--list", type=int, default=0, help="also print the K longest")
    ap.add_argument("dirs", nargs="*", default=["firmware"])
    a = ap.parse_args(argv)
    allf = []
    for d in a.dirs:
        for root, _, files in os.walk(d):
            for fn in sorted(files):
                if fn.endswith(".c"):
                    p = os.path.join(root, fn)
                    allf += [(n, p, line, ln) for n, line, ln in functions(p)]
    allf.sort(key=lambda t: -t[3])
    for n, p, line, ln in allf[:a.list]:
        print(f"{ln:5d}  {p}:{line} {n}")
    bad = [t for t in allf if t[3] > a.max]
    for n, p, line, ln in bad:
        print(f"check-func-length: {p}:{line}: {n} is {ln} lines (> {a.max}): split it along its "
              "steps", file=sys.stderr)
    if not bad:
        print(f"check-func-length: {len(allf)} functions in {' '.join(a.dirs)}, none over "
              f"{a.max} lines (longest: {allf[0][0]}, {allf[0][3]})" if allf else
              "check-func-length: no functions")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
