#!/usr/bin/env python3
"""Size, memory, library and stack check of one bare-metal image (docs/mcu.md).

  check_image.py ELF --objdir DIR --flash-max BYTES --ram-max BYTES [--stack-max BYTES]
                 [--root main] [--isr cm_systick_isr] [--allow-lib memcpy,...]

- Sizes from `arm-none-eabi-size -A`: flash = .text + .ARM.exidx + .data (load image);
  RAM = .data + .bss + .stack (the reserved stack region, __stack_size in the linker script).
- The largest objects (functions and data) from `arm-none-eabi-nm --size-sort`.
- C library: every archive member the linker pulled (the map's "Archive member included"
  list) must be a string.h / math.h function or a libgcc helper; no syscall, no heap
  (_sbrk, malloc, ... must be absent from the symbol table).
- Stack: worst path through the call graph of -fcallgraph-info=su (.ci files next to the
  objects, frame sizes from -fstack-usage), from --root plus the deepest --isr with the
  Cortex-M exception frame (26 words with the FP context); functions outside the graph
  (newlib's string functions) are charged LIB_FRAME bytes. Dynamic frames or recursion fail.
Exit 1 if a budget is exceeded or a forbidden symbol/library member is present.
"""
import argparse
import glob
import os
import re
import subprocess
import sys

LIB_FRAME = 64  # bytes charged to a library function not in the graph (newlib mem*/str*)
EXC_FRAME = 26 * 4  # exception entry with FP context (ARMv7-M B1.5.7)
FORBIDDEN = {"malloc", "free", "calloc", "realloc", "_sbrk", "sbrk", "_sbrk_r", "_malloc_r",
             "_write", "_read", "_open", "_close", "_lseek", "_fstat", "_isatty", "_exit",
             "_kill", "_getpid", "printf", "fprintf", "sprintf", "snprintf", "puts", "fopen",
             "__libc_init_array", "exit", "abort"}
LIBC_OK = {"memcpy", "memmove", "memset", "memcmp", "memchr", "strlen", "strcmp", "strncmp",
           "strcpy", "strncpy", "strcat", "strncat", "strchr"}


def run(*cmd):
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def sizes(elf):
    sec = {}
    for line in run("arm-none-eabi-size", "-A", elf).splitlines():
        f = line.split()
        if len(f) >= 3 and f[0].startswith("."):
            sec[f[0]] = int(f[1])
    flash = sec.get(".text", 0) + sec.get(".ARM.exidx", 0) + sec.get(".data", 0)
    ram = sec.get(".data", 0) + sec.get(".bss", 0) + sec.get(".stack", 0)
    return flash, ram, sec


def largest(elf, n=8):
    rows = []
    for line in run("arm-none-eabi-nm", "--size-sort", "-S", elf).splitlines():
        f = line.split()
        if len(f) == 4:
            rows.append((int(f[1], 16), f[2], f[3]))
    return sorted(rows, reverse=True)[:n]


def lib_members(mapfile):
    text = open(mapfile).read()
    m = re.search(r"Archive member included to satisfy reference by file \(symbol\)\n(.*?)\n\n\S",
                  text, re.S)
    out = []
    if m:
        for lib, member, sym in re.findall(r"([^/\s]+\.a)\(([^)]+)\)\s*\n\s+\S+ \(([^)]+)\)",
                                           m.group(1)):
            out.append((lib, member, sym))
    return out


def symbols(elf):
    return {f.split()[-1] for f in run("arm-none-eabi-nm", elf).splitlines() if f.strip()}


def call_graph(objdir):
    frame, edges, kind = {}, {}, {}
    for ci in glob.glob(os.path.join(objdir, "**", "*.ci"), recursive=True):
        for line in open(ci):
            m = re.match(r'node: \{ title: "([^"]+)" label: "([^"]*)"', line)
            if m:
                title, label = m.groups()
                s = re.search(r"(\d+) bytes \((\w+)\)", label)
                if s:
                    frame[title] = int(s.group(1))
                    kind[title] = s.group(2)
                continue
            m = re.match(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', line)
            if m:
                edges.setdefault(m.group(1), set()).add(m.group(2))
    return frame, edges, kind


def worst_path(root, frame, edges, kind, problems):
    memo = {}

    def walk(fn, stack):
        if fn in stack:
            problems.append("recursion: " + " -> ".join(stack + [fn]))
            return 0, [fn]
        if fn in memo:
            return memo[fn]
        if fn not in frame:
            res = (LIB_FRAME, [fn + "(lib)"])
            memo[fn] = res
            return res
        if kind.get(fn) not in ("static", "bounded"):
            problems.append(f"{fn}: {kind.get(fn)} stack frame")
        best = (0, [])
        for callee in sorted(edges.get(fn, ())):
            if callee == "__indirect_call":
                problems.append(f"{fn}: indirect call (not analysed)")
                continue
            d, p = walk(callee, stack + [fn])
            if d > best[0]:
                best = (d, p)
        res = (frame[fn] + best[0], [fn] + best[1])
        memo[fn] = res
        return res

    return walk(root, [])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("elf")
    ap.add_argument("--objdir", required=True)
    ap.add_argument("--flash-max", type=int, required=True)
    ap.add_argument("--ram-max", type=int, required=True)
    ap.add_argument("--stack-max", type=int, default=0, help="default: the .stack region")
    ap.add_argument("--root", default="cm_reset_handler")
    ap.add_argument("--isr", action="append", default=[])
    ap.add_argument("--name", default=None)
    a = ap.parse_args()
    name = a.name or os.path.basename(a.elf)
    fail = []
    flash, ram, sec = sizes(a.elf)
    print(f"{name}: flash {flash} B (budget {a.flash_max}), RAM {ram} B (budget {a.ram_max}; "
          f".data {sec.get('.data', 0)} + .bss {sec.get('.bss', 0)} + stack {sec.get('.stack', 0)})")
    if flash > a.flash_max:
        fail.append(f"flash {flash} > {a.flash_max}")
    if ram > a.ram_max:
        fail.append(f"RAM {ram} > {a.ram_max}")
    print(f"{name}: largest objects: " +
          ", ".join(f"{s} {t} {sz}" for sz, t, s in largest(a.elf)))
    members = lib_members(a.elf[:-4] + ".map")
    pulled = []
    for lib, member, sym in members:
        pulled.append(f"{lib}:{sym}")
        if lib.startswith("libc") and sym not in LIBC_OK:
            fail.append(f"libc member {member} pulled in for {sym} (only string.h allowed)")
        if not (lib.startswith("libc") or lib.startswith("libm") or lib.startswith("libgcc")):
            fail.append(f"unexpected library {lib}({member})")
    print(f"{name}: library members: " + ", ".join(pulled))
    bad = sorted(symbols(a.elf) & FORBIDDEN)
    if bad:
        fail.append("forbidden symbols (syscalls / heap / stdio): " + ", ".join(bad))
    else:
        print(f"{name}: no heap, no syscalls, no stdio (none of {len(FORBIDDEN)} symbols present)")
    frame, edges, kind = call_graph(a.objdir)
    problems = []
    d_main, p_main = worst_path(a.root, frame, edges, kind, problems)
    d_isr, p_isr = -1, []
    for isr in a.isr:
        d, p = worst_path(isr, frame, edges, kind, problems)
        if d > d_isr:
            d_isr, p_isr = d, p
    d_isr = max(d_isr, 0)
    total = d_main + (d_isr + EXC_FRAME if a.isr else 0)
    stack_max = a.stack_max or sec.get(".stack", 0)
    print(f"{name}: worst stack {total} B (budget {stack_max}): {a.root} path {d_main} B "
          f"[{' > '.join(p_main)}]" + (f" + ISR {d_isr} B [{' > '.join(p_isr)}] + exception "
                                       f"frame {EXC_FRAME} B" if a.isr else ""))
    for p in sorted(set(problems)):
        fail.append("stack: " + p)
    if total > stack_max:
        fail.append(f"stack {total} > {stack_max}")
    for f in fail:
        print(f"{name}: FAIL: {f}")
    print(f"{name}: {'FAIL' if fail else 'ok'}")
    return 1 if fail else 0


if __name__ == "__main__":
    sys.exit(main())
