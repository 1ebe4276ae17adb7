"""CAN trace helpers: read candump -l logs (python-can), frame bit counts, bus load, and the
consistency check of the stand-in / firmware traffic against proto/cb.dbc (docs/can.md).

Bit counts (ISO 11898-1:2015):
  classic base frame: SOF, 11-bit ID, RTR, IDE, r0, DLC, data, CRC-15 are dynamically stuffed;
      then CRC delimiter, ACK, ACK delimiter, 7 EOF, 3 intermission bits.
  CAN FD base frame: SOF, ID, RRS, IDE, FDF, res, BRS (17 bits at the nominal rate), then ESI,
      DLC, data (at the data rate when BRS), dynamically stuffed; then the stuff count (4 bits)
      and CRC-17 (<= 16 bytes) or CRC-21 with fixed stuff bits (one before the stuff count and one
      after every 4 bits: 6 or 7), the CRC delimiter, ACK, ACK delimiter, EOF, IFS at nominal.
  Worst-case dynamic stuffing: one stuff bit per 4 bits after the first 5 (floor((n-1)/4)).
  Exact stuffing: counted on the frame's actual bits (for classic frames including its CRC-15).
"""
import bisect
import collections
import statistics

from cantools.autosar import end_to_end as e2e

from cbtools.can import cb_can_layout as L

FD_DLC_LENS = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64]


def read_log(path):
    """All frames of a candump -l log as python-can Messages."""
    import can
    return list(can.LogReader(path))


def _bits(value, n):
    return [(value >> (n - 1 - i)) & 1 for i in range(n)]


def _stuff_positions(bits):
    """Positions (index into `bits`) after which a stuff bit is inserted."""
    out, run, last = [], 0, None
    for i, b in enumerate(bits):
        if b == last:
            run += 1
        else:
            run, last = 1, b
        if run == 5:
            out.append(i)
            last, run = 1 - b, 1  # the stuff bit is the complement and starts a new run
    return out


def _crc15(bits):
    crc = 0
    for b in bits:
        nxt = b ^ ((crc >> 14) & 1)
        crc = (crc << 1) & 0x7FFF
        if nxt:
            crc ^= 0x4599
    return crc


def _dlc(n):
    return FD_DLC_LENS.index(n) if n in FD_DLC_LENS else min(n, 8)


def frame_bits(msg, exact=False):
    """(nominal_bits, data_bits) of one frame on the wire, worst-case or exact stuffing."""
    n = len(msg.data)
    ext = msg.is_extended_id
    if not msg.is_fd:
        if ext:
            head = [0] + _bits(msg.arbitration_id >> 18, 11) + [1, 1] + \
                _bits(msg.arbitration_id & 0x3FFFF, 18) + [int(msg.is_remote_frame), 0, 0]
        else:
            head = [0] + _bits(msg.arbitration_id, 11) + [int(msg.is_remote_frame), 0, 0]
        payload = [] if msg.is_remote_frame else [b for byte in msg.data for b in _bits(byte, 8)]
        body = head + _bits(_dlc(n), 4) + payload
        body = body + _bits(_crc15(body), 15)
        stuff = len(_stuff_positions(body)) if exact else (len(body) - 1) // 4
        return len(body) + stuff + 3 + 7 + 3, 0
    if ext:
        arb = [0] + _bits(msg.arbitration_id >> 18, 11) + [1, 1] + \
            _bits(msg.arbitration_id & 0x3FFFF, 18) + [0, 1, 0, int(msg.bitrate_switch)]
    else:
        arb = [0] + _bits(msg.arbitration_id, 11) + [0, 0, 1, 0, int(msg.bitrate_switch)]
    data = [int(msg.error_state_indicator)] + _bits(_dlc(n), 4) + \
        [b for byte in msg.data for b in _bits(byte, 8)]
    crc_len = 17 if n <= 16 else 21
    fixed = 4 + crc_len + (1 + (4 + crc_len) // 4)  # stuff count + CRC + fixed stuff bits
    if exact:
        pos = _stuff_positions(arb + data)
        s_arb = sum(1 for p in pos if p < len(arb))
        s_data = len(pos) - s_arb
    else:
        s_arb = (len(arb) - 1) // 4
        s_data = (len(arb) + len(data) - 1) // 4 - s_arb
    nominal = len(arb) + s_arb + 1 + 1 + 1 + 7 + 3  # + CRC delim, ACK, ACK delim, EOF, IFS
    dbits = len(data) + s_data + fixed
    if not msg.bitrate_switch:
        return nominal + dbits, 0
    return nominal, dbits


def frame_time_s(msg, exact=False, nominal=L.NOMINAL_BITRATE, data=L.DATA_BITRATE):
    nb, db = frame_bits(msg, exact)
    return nb / nominal + db / data


def _duration(msgs):
    ts = sorted(m.timestamp for m in msgs)
    by_id = collections.defaultdict(list)
    for m in msgs:
        by_id[m.arbitration_id].append(m.timestamp)
    ids = max(by_id.values(), key=len)
    per = statistics.median(b - a for a, b in zip(ids, ids[1:])) if len(ids) > 1 else 0.0
    return ts[-1] - ts[0] + per


def bus_load(msgs, duration_s=None, nominal=L.NOMINAL_BITRATE, data=L.DATA_BITRATE):
    """Bus load of one bus's frames: busy time / duration, worst-case and exact stuffing."""
    if not msgs:
        return {"frames": 0, "duration_s": 0.0, "load_worst": 0.0, "load_exact": 0.0}
    dur = duration_s if duration_s else _duration(msgs)
    worst = sum(frame_time_s(m, False, nominal, data) for m in msgs)
    exact = sum(frame_time_s(m, True, nominal, data) for m in msgs)
    return {"frames": len(msgs), "duration_s": dur, "load_worst": worst / dur,
            "load_exact": exact / dur}


def budget():
    """Budgeted load per bus at the 1 kHz rates (one command + one state per joint per cycle),
    worst-case stuffing, from the DBC lengths. Returns {bus: (frames/cycle, us/cycle, load)}."""
    import can
    out = {}
    for b, bus in enumerate(L.BUSES):
        cmd = can.Message(arbitration_id=L.cmd_id(b), data=bytes(L.CMD_LEN), is_fd=True,
                          bitrate_switch=True, is_extended_id=False)
        st = can.Message(arbitration_id=L.state_id(0), data=bytes(L.STATE_LEN), is_fd=True,
                         bitrate_switch=True, is_extended_id=False)
        us = 1e6 * (frame_time_s(cmd) + len(L.BUS_JOINTS[b]) * frame_time_s(st))
        out[bus] = (1 + len(L.BUS_JOINTS[b]), us, us / L.CYCLE_US)
    return out


def check_traffic(logs, db, cycles, period_us=L.CYCLE_US, lockstep=True, inject=False,
                  max_period_factor=1.25):
    """Checks the stand-in traffic (tests/can/cb_can_standin.c) in per-bus logs.

    logs: {bus index: [Message]} (bus order = L.BUSES). lockstep: simulated time stamps, every
    period exact. Otherwise (kernel time stamps of a real-time run) the median period must lie
    in [0.95, max_period_factor] x period (max_period_factor None: no upper bound, for a machine
    too slow for real time). Every command sequence counter must follow its predecessor.
    Returns (problems, report)."""
    problems, report = [], {}
    names = L.joint_names()

    def period_ok(med):
        if lockstep:
            return abs(med - period_us) < 1e-3
        return med >= 0.95 * period_us and (max_period_factor is None or
                                            med <= max_period_factor * period_us)
    for b, msgs in logs.items():
        cid = L.cmd_id(b)
        own = {cid} | {L.state_id(j) for j in L.BUS_JOINTS[b]}
        extra = {0x7F0} if (inject and b == 0) else set()
        stray = [m for m in msgs if m.arbitration_id not in own | extra]
        if stray:
            problems.append("bus %d: %d frames with foreign IDs (first 0x%X)"
                            % (b, len(stray), stray[0].arbitration_id))
        cmds = [m for m in msgs if m.arbitration_id == cid and len(m.data) == L.CMD_LEN]
        # the injected duplicate repeats its original's payload (sequence counter included)
        dedup = []
        for m in cmds:
            if inject and dedup and m.data == dedup[-1].data:
                continue
            dedup.append(m)
        cmds = dedup
        rep = {"commands": len(cmds), "states": {}, "load": bus_load(msgs)}
        if len(cmds) != cycles:
            problems.append("bus %d: %d command frames, expected %d" % (b, len(cmds), cycles))
        periods = [1e6 * (q.timestamp - p.timestamp) for p, q in zip(cmds, cmds[1:])]
        if periods:
            med = statistics.median(periods)
            rep["cmd_period_median_us"] = med
            rep["cmd_period_max_us"] = max(periods)
            if not period_ok(med):
                problems.append("bus %d: command period %.1f us, expected %d" % (b, med, period_us))
            if lockstep and any(abs(p - period_us) > 1e-3 for p in periods):
                problems.append("bus %d: lockstep command periods not exact" % b)
        # every frame of a CB ID must carry a valid E2E Profile 5 CRC (cantools' implementation)
        bad_crc = [m for m in msgs if m.arbitration_id in own and
                   len(m.data) == (L.CMD_LEN if m.arbitration_id == cid else L.STATE_LEN) and
                   not e2e.check_profile5_crc(bytes(m.data), L.e2e_data_id(m.arbitration_id))]
        if bad_crc:
            problems.append("bus %d: %d frames with a bad E2E CRC (first ID 0x%X)"
                            % (b, len(bad_crc), bad_crc[0].arbitration_id))
        # decoded values: each state must echo the latest command with its sequence counter
        cmd_t = [m.timestamp for m in cmds]
        cmd_dec = [db.decode_message(m.arbitration_id, m.data, decode_choices=False)
                   for m in cmds]
        jumps = sum(1 for p, q in zip(cmd_dec, cmd_dec[1:]) if (q["Seq"] - p["Seq"]) % 256 != 1)
        if jumps:
            problems.append("bus %d: %d command sequence counter jumps" % (b, jumps))
        for j in L.BUS_JOINTS[b]:
            sid = L.state_id(j)
            sts = [m for m in msgs if m.arbitration_id == sid]
            rep["states"][names[j]] = len(sts)
            if len(sts) != cycles:
                problems.append("bus %d: %s: %d state frames, expected %d"
                                % (b, names[j], len(sts), cycles))
            bad = 0
            for m in sts:
                s = db.decode_message(sid, m.data, decode_choices=False)
                k = bisect.bisect_right(cmd_t, m.timestamp) - 1
                while k >= 0 and cmd_dec[k]["Seq"] != s["Seq"]:
                    k -= 1
                if k < 0:
                    bad += 1
                    continue
                c = cmd_dec[k]
                if (abs(s["Tau"] - c[names[j] + "_TauDes"]) > 1e-6 or
                        abs(s["Q"] - c[names[j] + "_QDes"]) > 0.5e-4 + 1e-6 or
                        s["Mode"] != c[names[j] + "_Mode"] or
                        abs(s["RodForce"] - 20 * c[names[j] + "_TauDes"]) > 0.5 + 1e-6):
                    bad += 1
            if bad:
                problems.append("bus %d: %s: %d state frames inconsistent with the commands"
                                % (b, names[j], bad))
            sp = [1e6 * (q.timestamp - p.timestamp) for p, q in zip(sts, sts[1:])]
            if sp and not period_ok(statistics.median(sp)):
                problems.append("bus %d: %s: state period %.1f us" % (b, names[j],
                                                                       statistics.median(sp)))
        if rep["load"]["load_worst"] >= 0.5 and lockstep:
            problems.append("bus %d: load %.1f %% >= 50 %%" % (b, 100 * rep["load"]["load_worst"]))
        report[L.BUSES[b]] = rep
    return problems, report


#: error-frame classes (can_id bits of an error frame, <linux/can/error.h>)
ERR_FLAG = 0x20000000
ERR_CLASSES = {0x001: "tx_timeout", 0x002: "lostarb", 0x004: "crtl", 0x008: "prot",
               0x010: "trx", 0x020: "ack", 0x040: "busoff", 0x080: "buserror",
               0x100: "restarted", 0x200: "cnt"}


def read_error_frames(path):
    """Error frames of a candump -l log ("(t) IF 200000XX#DATA", CAN_ERR_FLAG in the ID):
    [{"t": s, "classes": [names], "data": bytes}]. python-can's LogReader keeps only bus
    errors (CAN_ERR_BUSERROR) as error frames and drops their class and data, so they are read
    from the text here (the injected faults' error frames: docs/faults.md)."""
    out = []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if len(parts) < 3 or "#" not in parts[2]:
                continue
            ident, _, data = parts[2].partition("#")
            if len(ident) != 8:
                continue
            can_id = int(ident, 16)
            if not can_id & ERR_FLAG:
                continue
            out.append({"t": float(parts[0].strip("()")),
                        "classes": [n for b, n in ERR_CLASSES.items() if can_id & b],
                        "data": bytes.fromhex(data)})
    return out
