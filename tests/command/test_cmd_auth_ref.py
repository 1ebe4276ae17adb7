"""firmware/command/cmd_auth against independent references: Python's hashlib / hmac on random
inputs, python-lcm's encoding of cblcm.command (the signed bytes are encode()[:-32]), and the
operator tools' signing (tools/hil/cbauth.py) verified by the C verifier. Also: the same
source builds for the bare-metal images (arm-none-eabi-gcc, the images' flags), with no
library call but memcpy/memset and within the per-function stack limit."""
import hashlib
import hmac
import os
import random
import shutil
import subprocess

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
from cbtools.hil import cbauth
from cbtools.lcm.lcmtypes import command

REF = os.path.join(ROOT, "build", os.environ.get("VARIANT", "rel"), "bin", "cmd_auth_ref")


@pytest.fixture(scope="module")
def ref():
    assert os.path.exists(REF), f"{REF} not built (make)"
    p = subprocess.Popen([REF], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def ask(line):
        p.stdin.write(line + "\n")
        p.stdin.flush()
        return p.stdout.readline().strip()
    yield ask
    p.stdin.close()
    p.wait(timeout=10)


def hx(b):
    return b.hex() if b else "-"


def test_sha256_random_inputs(ref):
    rng = random.Random(180)
    lengths = list(range(0, 130)) + [rng.randrange(130, 5000) for _ in range(40)]
    for n in lengths:
        m = rng.randbytes(n)
        assert ref(f"sha {hx(m)}") == hashlib.sha256(m).hexdigest(), n


def test_hmac_random_inputs(ref):
    rng = random.Random(2104)
    for i in range(300):
        key = rng.randbytes(rng.choice([0, 1, 16, 32, 63, 64, 65, 100, rng.randrange(0, 300)]))
        m = rng.randbytes(rng.randrange(0, 1500))
        want = hmac.new(key, m, hashlib.sha256).hexdigest()
        assert ref(f"hmac {hx(key)} {hx(m)}") == want, (len(key), len(m))


def random_command(rng):
    m = command()
    m.t_us = rng.randrange(-2**63, 2**63)
    m.seq = rng.randrange(-2**31, 2**31)
    m.arm_key = rng.randrange(-2**31, 2**31)
    m.mode = rng.randrange(-128, 128)
    m.set_mask = rng.randrange(0, 16)
    r = lambda n: [rng.uniform(-1e4, 1e4) for _ in range(n)]  # noqa: E731
    m.com_target_w, m.kp_com_N_m, m.kd_com_N_s_m = r(3), r(3), r(3)
    m.kp_rot_Nm_rad, m.kd_rot_Nm_s_rad = r(3), [float("nan"), -0.0, 5e-324]
    m.damping_Nm_s_rad = r(34)
    m.task_link = [rng.randrange(-2**15, 2**15) for _ in range(4)]
    m.task_pos_w = [r(3) for _ in range(4)]
    m.task_kp_N_m, m.task_kd_N_s_m = r(4), r(4)
    m.task_force_N = [r(3) for _ in range(4)]
    return m


def test_signature_is_hmac_of_the_lcm_encoding(ref):
    """C signs the message python-lcm encoded (decoded by lcm-gen's C decoder and converted
    as the WBC does) with exactly Python's HMAC over encode()[:-32]; and the C verifier
    accepts what the operator tools sign, and refuses a changed byte."""
    rng = random.Random(4231)
    for _ in range(60):
        key = rng.randbytes(32)
        nonce = rng.randrange(-2**63, 2**63)
        m = random_command(rng)
        m.nonce = nonce
        m.sig = bytes(32)
        want = hmac.new(key, m.encode()[:-32], hashlib.sha256).hexdigest()
        assert ref(f"sign {key.hex()} {nonce} {m.encode().hex()}") == want
        # operator side (cbauth.sign) -> C verifier
        m.mode, m.set_mask = 0, 2  # not a plain stop
        m.seq = rng.randrange(-2**31, 2**31)
        cbauth.sign(m, key, nonce)
        assert ref(f"check {key.hex()} {nonce} {m.t_us} {m.encode().hex()}") == "CMD_AUTH_OK"
        raw = bytearray(m.encode())
        i = rng.randrange(8, len(raw))
        raw[i] ^= 1 << rng.randrange(8)
        verdict = ref(f"check {key.hex()} {nonce} {m.t_us} {raw.hex()}")
        assert verdict == "CMD_AUTH_BAD_SIG" or (i >= len(raw) - 32 and verdict in (
            "CMD_AUTH_BAD_SIG", "CMD_AUTH_UNSIGNED")), (i, verdict)
        other = bytes(b ^ 0x80 for b in key)
        assert ref(f"check {other.hex()} {nonce} {m.t_us} {m.encode().hex()}") == \
            "CMD_AUTH_BAD_SIG"
        assert ref(f"check {key.hex()} {nonce ^ 1} {m.t_us} {m.encode().hex()}") == \
            "CMD_AUTH_NONCE"


def test_key_file_handling(tmp_path):
    p = tmp_path / "k" / "robot.key"
    path, created = cbauth.create_key(str(p))
    assert created and os.stat(path).st_mode & 0o777 == 0o600
    key = cbauth.load_key(str(p))
    assert len(key) == 32
    assert cbauth.create_key(str(p)) == (str(p), False)  # kept
    assert cbauth.load_key(str(p)) == key
    os.chmod(p, 0o644)
    with pytest.raises(cbauth.KeyError_, match="chmod 600"):
        cbauth.load_key(str(p))
    with pytest.raises(cbauth.KeyError_, match="make key"):
        cbauth.load_key(str(tmp_path / "absent.key"))


MCU_FLAGS = ["-std=c11", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wvla", "-Werror", "-O2",
             "-ffunction-sections", "-fdata-sections", "-fno-common", "-fno-short-enums",
             "-ffreestanding", f"-I{ROOT}/build/gen", f"-I{ROOT}/firmware",
             f"-I{ROOT}/firmware/common"]


@pytest.mark.parametrize("cpu,frame_max", [
    (["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"], 512),
    (["-mcpu=cortex-m7", "-mthumb", "-mfpu=fpv5-d16", "-mfloat-abi=hard"], 4096)])
def test_builds_for_the_bare_metal_images(tmp_path, cpu, frame_max):
    cc = shutil.which("arm-none-eabi-gcc")
    if cc is None:
        pytest.fail("missing dependency: gcc-arm-none-eabi (tools/setup.sh CB_SETUP_EXTRA=mcu)")
    obj = tmp_path / "cmd_auth.o"
    subprocess.run([cc, *MCU_FLAGS, *cpu, f"-Wstack-usage={frame_max}",
                    "-c", os.path.join(ROOT, "firmware", "command", "cmd_auth.c"), "-o", str(obj)],
                   check=True, capture_output=True, text=True)
    nm = subprocess.run(["arm-none-eabi-nm", "-u", str(obj)], check=True, capture_output=True,
                        text=True).stdout.split()
    undefined = {s for s in nm if s != "U"}
    assert undefined <= {"memcpy", "memset"}, undefined


def test_known_answers_on_the_cortex_m7(tmp_path):
    """cmd_auth cross-built with the M7 image's flags and start-up code, run in QEMU
    (mps2-an500, as `make test-mcu` runs the WBC image): its tags equal Python's."""
    cc, qemu = shutil.which("arm-none-eabi-gcc"), shutil.which("qemu-system-arm")
    if cc is None or qemu is None:
        pytest.fail("missing dependency: gcc-arm-none-eabi / qemu-system-arm "
                    "(tools/setup.sh CB_SETUP_EXTRA=mcu)")
    mcu = os.path.join(ROOT, "firmware", "port", "mcu")
    cpu = ["-mcpu=cortex-m7", "-mthumb", "-mfpu=fpv5-d16", "-mfloat-abi=hard"]
    elf = tmp_path / "auth_kat_m7.elf"
    srcs = [os.path.join(ROOT, "tests", "command", "auth_kat_mcu.c"),
            os.path.join(ROOT, "firmware", "command", "cmd_auth.c"),
            os.path.join(ROOT, "firmware", "common", "cb_status.c"),
            os.path.join(mcu, "cm_startup.c"), os.path.join(mcu, "cm_semihost.c"),
            os.path.join(mcu, "cm_systick.c")]
    subprocess.run([cc, *MCU_FLAGS, *cpu, "-Wstack-usage=4096", f"-I{mcu}", "-nostdlib",
                    "-nostartfiles", "-T", os.path.join(mcu, "wbc_m7.ld"), f"-L{mcu}",
                    "-Wl,--gc-sections", "-o", str(elf), *srcs, "-Wl,--no-enum-size-warning",
                    "-Wl,--start-group", "-lc", "-lm", "-lgcc", "-Wl,--end-group"],
                   check=True, capture_output=True, text=True)
    p = subprocess.run([qemu, "-M", "mps2-an500", "-cpu", "cortex-m7", "-nographic", "-monitor",
                        "none", "-serial", "none", "-semihosting-config",
                        "enable=on,target=native,arg=auth_kat", "-kernel", str(elf)],
                       capture_output=True, text=True, timeout=120)
    out = p.stdout + p.stderr  # the semihosting console
    assert p.returncode == 0 and "verdicts ok" in out, out
    got = dict(line.split(" ", 1) for line in out.splitlines() if " " in line
               and not line.startswith("verdicts"))
    msg = bytes((i * 7 + 3) & 0xFF for i in range(1000))
    key = bytes(0xA0 + i for i in range(32))
    assert got["sha_abc"] == hashlib.sha256(b"abc").hexdigest()
    assert got["sha_1000"] == hashlib.sha256(msg).hexdigest()
    assert got["hmac_333"] == hmac.new(key, msg[:333], hashlib.sha256).hexdigest()
    assert got["hmac_longkey"] == hmac.new(msg[:131], msg[200:250], hashlib.sha256).hexdigest()
    m = command()
    m.t_us, m.seq, m.set_mask, m.task_link = 1000000, 42, 2, [-1] * 4
    m.kp_com_N_m, m.kd_com_N_s_m = [400.0] * 3, [300.0, 301.0, 302.0]
    m.kp_rot_Nm_rad, m.kd_rot_Nm_s_rad = [500.0] * 3, [50.0] * 3
    cbauth.sign(m, key, 0x0123456789abcdef)
    assert got["cmd_sig"] == m.sig.hex()
