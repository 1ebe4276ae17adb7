#!/usr/bin/env python3
"""The committed WBC input recording (tests/mcu/wbc_hil_in.xz, docs/mcu.md): the first N ticks
of a cb_wbc_fw --record-golden input file (wbc_in.bin, firmware/replay/cm_wbc_replay.h),
stored byte-transposed (byte k of every record, then byte k+1, ...: constant and slowly
changing bytes become long runs) and xz-compressed (delta + LZMA2). Standard library only.

  wbc_hil_pack.py pack RUN_DIR/wbc_in.bin OUT.xz [--ticks 3000]
  wbc_hil_pack.py unpack IN.xz OUT.bin          (the wbc_in.bin prefix, byte for byte)
"""
import argparse
import lzma
import struct
import sys

MAGIC_IN = b"CBWGIN01"
MAGIC_PACK = b"CBWGTX01"
FILTERS = [{"id": lzma.FILTER_DELTA, "dist": 1},
           {"id": lzma.FILTER_LZMA2, "preset": 9 | lzma.PRESET_EXTREME}]


def parse_header(d):
    if len(d) < 32 or d[:8] != MAGIC_IN:
        raise SystemExit("wbc_hil_pack: not a WBC input recording (CBWGIN01)")
    hdr_len, rec_len = struct.unpack_from("<II", d, 8)
    if (len(d) - hdr_len) % rec_len:
        raise SystemExit("wbc_hil_pack: the recording ends inside a record")
    return hdr_len, rec_len, (len(d) - hdr_len) // rec_len


def pack(src, dst, ticks):
    d = open(src, "rb").read()
    hdr_len, rec_len, n = parse_header(d)
    if n < ticks:
        raise SystemExit(f"wbc_hil_pack: {src} has {n} ticks, {ticks} wanted")
    body = d[hdr_len:hdr_len + ticks * rec_len]
    for i in range(ticks):  # the replay needs ticks 0..N-1 without a gap
        (seq,) = struct.unpack_from("<I", body, i * rec_len)
        if seq != i:
            raise SystemExit(f"wbc_hil_pack: record {i} has tick counter {seq}")
    cols = b"".join(body[k::rec_len] for k in range(rec_len))
    blob = MAGIC_PACK + struct.pack("<III", hdr_len, rec_len, ticks) + d[:hdr_len] + cols
    with open(dst, "wb") as f:
        f.write(lzma.compress(blob, format=lzma.FORMAT_XZ, filters=FILTERS))
    return ticks, len(d[:hdr_len]) + len(body)


def unpack(src, dst):
    blob = lzma.decompress(open(src, "rb").read())
    if blob[:8] != MAGIC_PACK:
        raise SystemExit("wbc_hil_pack: not a packed WBC recording (CBWGTX01)")
    hdr_len, rec_len, ticks = struct.unpack_from("<III", blob, 8)
    o = 20
    hdr, cols = blob[o:o + hdr_len], blob[o + hdr_len:]
    if len(cols) != ticks * rec_len:
        raise SystemExit("wbc_hil_pack: truncated packed recording")
    body = bytearray(ticks * rec_len)
    for k in range(rec_len):
        body[k::rec_len] = cols[k * ticks:(k + 1) * ticks]
    with open(dst, "wb") as f:
        f.write(hdr)
        f.write(body)
    return ticks


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("pack")
    p.add_argument("src")
    p.add_argument("dst")
    p.add_argument("--ticks", type=int, default=3000)
    u = sub.add_parser("unpack")
    u.add_argument("src")
    u.add_argument("dst")
    a = ap.parse_args(argv)
    if a.cmd == "pack":
        n, raw = pack(a.src, a.dst, a.ticks)
        import os
        print(f"wbc_hil_pack: {n} ticks, {raw} bytes -> {a.dst} ({os.path.getsize(a.dst)} bytes)")
    else:
        n = unpack(a.src, a.dst)
        print(f"wbc_hil_pack: {n} ticks -> {a.dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
