"""Load CB LCM logs (lcm-logger format) into numpy arrays, one table per channel.

    log = cblog.load("build/runs/x/run.lcmlog")
    st = log["CB_STATE"]             # cblog.Channel
    st.t_us                          # (N,) int64, simulated time of each message
    st["q_rad"]                      # (N, 34) float64
    log["CB_WBC"]["f_S_des_N"]       # (N, 8, 3)
    log["CB_CMD_ACK"]["text_str"]    # (N,) str, NUL padding stripped (byte[] fields)
    st.recv_utime                    # (N,) int64, logger receive time (host clock, us)

Messages are decoded with the Python types generated from proto/lcm/*.lcm
(build/gen/lcm/python/cblcm) and matched by fingerprint, so a channel carrying an unknown
or old type is counted in `log.unknown` instead of being decoded wrongly.
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Optional

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
GEN_PY = os.path.join(ROOT, "build", "gen", "lcm", "python")

import lcm  # noqa: E402
from cbtools.lcm import lcmtypes as cblcm

#: Channel name -> LCM type (class). Same names as firmware/telemetry/tlm_channels.h
#: (tests/lcm checks that the two lists agree).
CHANNELS = {
    "CB_STATE": cblcm.robot_state,
    "CB_WBC": cblcm.wbc_state,
    "CB_JOINTS": cblcm.joint_status,
    "CB_TRUTH": cblcm.truth,
    "CB_CMD": cblcm.command,
    "CB_CMD_ACK": cblcm.command_ack,
    "CB_PUSH": cblcm.push,
    "CB_FAULT": cblcm.fault,
}

#: All generated types, by class name.
TYPES = {name: getattr(cblcm, name) for name in
         ("robot_state", "wbc_state", "joint_status", "truth", "command", "command_ack", "push",
          "fault")}

DEFAULT_URL = "tcpq://127.0.0.1:7700"

_NP_DTYPE = {"int8_t": np.int8, "int16_t": np.int16, "int32_t": np.int32, "int64_t": np.int64,
             "float": np.float32, "double": np.float64, "boolean": np.bool_, "byte": np.uint8}


def lcm_url() -> str:
    """The URL every CB tool uses: $LCM_DEFAULT_URL or tcpq://127.0.0.1:7700."""
    return os.environ.get("LCM_DEFAULT_URL") or DEFAULT_URL


def fingerprint(cls) -> bytes:
    """8-byte packed fingerprint that starts every encoded message of `cls`."""
    return cls._get_packed_fingerprint()


_BY_FP = {fingerprint(c): c for c in TYPES.values()}


def decode(data: bytes):
    """Decode one message of any CB type (by its fingerprint); None if the type is unknown."""
    cls = _BY_FP.get(bytes(data[:8]))
    return None if cls is None else cls.decode(data)


def to_dict(msg) -> dict:
    """Plain dict of a decoded message (arrays as nested lists/tuples, bytes as bytes)."""
    return {k: getattr(msg, k) for k in msg.__slots__}


def text(b) -> str:
    """byte[] text field (NUL padded ASCII) -> str."""
    return bytes(b).split(b"\0", 1)[0].decode("ascii", "replace")


@dataclass
class Channel:
    """All messages of one channel, each field stacked along a first axis of length N."""
    name: str
    type: type
    recv_utime: np.ndarray
    fields: Dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.recv_utime)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.fields[key]

    def __getattr__(self, key: str) -> np.ndarray:
        try:
            return self.__dict__["fields"][key]
        except KeyError:
            raise AttributeError(key) from None

    def keys(self) -> List[str]:
        return list(self.fields)


@dataclass
class Log:
    channels: Dict[str, Channel]
    unknown: Dict[str, int]  # channel -> messages whose fingerprint matched no CB type

    def __getitem__(self, ch: str) -> Channel:
        return self.channels[ch]

    def __contains__(self, ch: str) -> bool:
        return ch in self.channels

    def keys(self) -> List[str]:
        return list(self.channels)


def _stack(cls, msgs: list) -> Dict[str, np.ndarray]:
    out = {}
    for name, tname, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        dtype = _NP_DTYPE.get(tname)
        vals = [getattr(m, name) for m in msgs]
        if dtype is None:  # string or nested type: keep python objects
            out[name] = np.array(vals, dtype=object)
            continue
        if tname == "byte" and dims:
            # a python-lcm publisher that left a byte array at its default b"" sent it short
            # (e.g. an unsigned CB_CMD's sig): zero-padded, as the WBC decodes it
            size = int(np.prod([int(d) for d in dims]))
            arr = np.array([np.frombuffer(bytes(v).ljust(size, b"\0"), dtype=np.uint8)
                            for v in vals], dtype=np.uint8)
            arr = arr.reshape((len(msgs),) + tuple(int(d) for d in dims))
            out[name] = arr
            if len(dims) == 1:
                out[name + "_str"] = np.array([text(v) for v in vals], dtype=object)
            continue
        arr = np.array(vals, dtype=dtype)
        if dims:
            arr = arr.reshape((len(msgs),) + tuple(int(d) for d in dims))
        out[name] = arr
    return out


def load(path: str, channels: Optional[Iterable[str]] = None) -> Log:
    """Read an lcm-logger file; decode every message of a known CB type.

    channels: restrict to these channel names (default: all). Channels with a known name but
    a foreign fingerprint, and channels of unknown types, are counted in Log.unknown."""
    want = set(channels) if channels is not None else None
    raw: Dict[str, list] = {}
    utime: Dict[str, list] = {}
    types: Dict[str, type] = {}
    unknown: Dict[str, int] = {}
    for ev in lcm.EventLog(str(path), "r"):
        if want is not None and ev.channel not in want:
            continue
        cls = _BY_FP.get(bytes(ev.data[:8]))
        if cls is None or (ev.channel in types and types[ev.channel] is not cls):
            unknown[ev.channel] = unknown.get(ev.channel, 0) + 1
            continue
        types[ev.channel] = cls
        raw.setdefault(ev.channel, []).append(cls.decode(ev.data))
        utime.setdefault(ev.channel, []).append(ev.timestamp)
    chans = {}
    for ch, msgs in raw.items():
        chans[ch] = Channel(ch, types[ch], np.array(utime[ch], dtype=np.int64),
                            _stack(types[ch], msgs))
    return Log(chans, unknown)


def main(argv=None) -> int:
    """`python tools/lcm/cblog.py LOG`: per-channel summary (count, type, t_us span, rate)."""
    import argparse
    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("log")
    a = ap.parse_args(argv)
    log = load(a.log)
    for ch in sorted(log.channels):
        c = log[ch]
        t = c.t_us
        span = (t[-1] - t[0]) * 1e-6 if len(t) > 1 else 0.0
        rate = (len(t) - 1) / span if span > 0 else float("nan")
        print(f"{ch:12s} {c.type.__name__:13s} n={len(c):7d} t_us=[{t[0]}, {t[-1]}] "
              f"rate={rate:8.1f} Hz (sim)")
    for ch, n in sorted(log.unknown.items()):
        print(f"{ch:12s} {'?':13s} n={n:7d} (unknown fingerprint)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
