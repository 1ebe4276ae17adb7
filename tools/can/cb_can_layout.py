"""CB robot CAN network layout: buses, IDs, frames and signals (docs/can.md).

This is the one description of the network: the DBC generator (gen_dbc.py -> proto/cb.dbc),
the C layout generator (gen_can_layout_c.py -> build/gen/cb_can_layout.h: IDs, lengths,
signal bits and scales, bus map, which the C codec firmware/can/cb_can_frames.c uses) and the
bus-load budget (busload.py) all read it; tests/can/test_can_dbc.py checks the C codec
against the DBC through cantools (an independent decoder).
"""
import os
import re

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))

# Bit timing (docs/can.md "Bit rates"): CAN FD, 1 Mbit/s arbitration, 10 Mbit/s data phase
# (8 Mbit/s until the E2E header made the state frame 16 bytes: 50.6 % worst case at 8 Mbit/s).
NOMINAL_BITRATE = 1_000_000
DATA_BITRATE = 10_000_000
CYCLE_US = 1000  # CB_WBC_PERIOD_US (firmware/common/cb_config.h)

# Buses in index order; default interface names vcan0..vcan4 (can0..can4 on a robot).
BUSES = ["r_leg", "l_leg", "torso_neck", "r_arm", "l_arm"]
SLOTS_PER_BUS = 7
# Joints of each bus in slot order (firmware joint indices, build/gen/cb_model.h).
BUS_JOINTS = [
    list(range(0, 7)),
    list(range(7, 14)),
    [14, 15, 16, 31, 32, 33],
    list(range(17, 24)),
    list(range(24, 31)),
]

CMD_ID_BASE = 0x100  # + bus
STATE_ID_BASE = 0x200  # + joint
CMD_LEN = 48
STATE_LEN = 16

# End-to-end protection (docs/can.md "End-to-end protection"), AUTOSAR E2E Profile 5 with
# Offset 0: bytes 0-1 the CRC (little endian), byte 2 the 8-bit counter. The CRC is
# CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor; AUTOSAR
# Crc_CalculateCRC16) over bytes 2..len-1, then the data ID's low and high byte. The data ID
# is not sent; each frame's is its 11-bit CAN ID, so a frame that lands on another ID fails.
E2E_PROFILE = "P05"
E2E_CRC_START, E2E_CRC_LEN = 0, 16
E2E_SEQ_START = 16
# A counter step outside 1..E2E_MAX_DELTA is not committed until the next frame confirms it
# (follows it by 1..E2E_MAX_DELTA): Profile 5's MaxDeltaCounter.
E2E_MAX_DELTA = 15


def e2e_data_id(frame_id):
    return frame_id & 0x7FF

MODES = {0: "off", 1: "torque", 2: "position", 3: "velocity", 4: "clear_faults"}
FAULT_BITS = [
    "FltEncoder", "FltForceSensor", "FltValve", "FltPosLimit", "FltVelLimit", "FltTauLimit",
    "FltCmdTimeout", "FltCmdInvalid", "FltOverTemp", "FltSupplyPressure", "FltWatchdog",
    "FltLatched",
]

# (name, start_bit, length, signed, scale, unit, comment); Intel byte order (little endian).
# The most negative raw value of every signed physical signal is reserved: it means "not a
# number" and receivers reject the frame (CB_CAN_REJ_NAN).
E2E_CRC_SIG = ("Crc", E2E_CRC_START, E2E_CRC_LEN, False, 1, "",
               "E2E Profile 5 CRC-16 over bytes 2.. and the data ID (= the CAN ID)")
CMD_HEADER = [E2E_CRC_SIG,
              ("Seq", E2E_SEQ_START, 8, False, 1, "",
               "E2E counter: command sequence counter, +1 per cycle, wraps")]
CMD_SLOT0_BYTE = 6  # slot k's values start at byte 6 + 6 k


def cmd_slot_signals(slot):
    byte = CMD_SLOT0_BYTE + 6 * slot
    return [
        ("Mode", 24 + 3 * slot, 3, False, 1, "", "joint mode (VAL_ table)"),
        ("TauDes", 8 * byte, 16, True, 0.05, "N.m", "desired joint torque"),
        ("QDes", 8 * (byte + 2), 16, True, 1e-4, "rad", "desired joint angle"),
        ("DqDes", 8 * (byte + 4), 16, True, 1e-3, "rad/s", "desired joint velocity"),
    ]


STATE_SIGNALS = (
    [E2E_CRC_SIG,
     ("Seq", E2E_SEQ_START, 8, False, 1, "",
      "E2E counter: state sequence counter of this board, +1 per frame"),
     ("Mode", 24, 4, False, 1, "", "active joint mode (VAL_ table)")]
    + [(n, 28 + i, 1, False, 1, "", "fault bit %d" % i) for i, n in enumerate(FAULT_BITS)]
    + [("Q", 40, 24, True, 1e-6, "rad", "measured joint angle"),
       ("Dq", 64, 16, True, 1e-3, "rad/s", "measured joint velocity"),
       ("Tau", 80, 16, True, 0.05, "N.m", "measured joint torque (from the rod force)"),
       ("RodForce", 96, 16, True, 1.0, "N", "measured cylinder rod force")]
)
STATE_RSV_START = 112  # bytes 14-15 reserved, 0


def joint_names(header=None):
    """Joint names in firmware order, from the generated build/gen/cb_model.h."""
    header = header or os.path.join(ROOT, "build", "gen", "cb_model.h")
    names = {}
    with open(header) as f:
        for line in f:
            m = re.match(r"#define CB_J_([A-Z0-9_]+) (\d+)\s*$", line)
            if m:
                names[int(m.group(2))] = m.group(1)
    return [names[i] for i in range(len(names))]


def bus_of_joint(j):
    for b, js in enumerate(BUS_JOINTS):
        if j in js:
            return b
    raise ValueError(j)


def cmd_id(bus):
    return CMD_ID_BASE + bus


def state_id(joint):
    return STATE_ID_BASE + joint
