#!/usr/bin/env python3
"""Command authentication, operator side (docs/lcm.md "Command authentication",
firmware/command/cmd_auth.h): the robot key file and HMAC-SHA256 signing of CB_CMD.

    tools/hil/cbauth.py key [--path P] [--force]    create the robot key (`make key`)
    tools/hil/cbauth.py path                        print where the key is looked for

The key: ${CB_ROBOT_KEY} if set, else ${XDG_CONFIG_HOME:-$HOME/.config}/cb-balance/robot.key;
64 hex digits (32 random bytes from the OS), mode 0600, outside the source tree. The key is
never printed. A message is signed as sig = HMAC-SHA256(key, encode()[:-32]) of the LCM
message whose sig is zero (the last 32 bytes of the encoding are sig itself), with nonce = the
WBC's boot_nonce and seq > its cmd_seq, both read from CB_WBC.
"""
import argparse
import errno
import hashlib
import hmac
import os
import secrets
import stat
import sys

KEY_LEN = 32
SIG_LEN = 32


class KeyError_(RuntimeError):
    """A key problem, with a message that says what to do."""


def key_path(path=None):
    if path:
        return path
    env = os.environ.get("CB_ROBOT_KEY")
    if env:
        return env
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    return os.path.join(base, "cb-balance", "robot.key")


def load_key(path=None):
    """The 32-byte key; KeyError_ with a readable reason (never the key's content)."""
    p = key_path(path)
    try:
        # as the WBC reads it (robot_key.c): not through a symlink, a FIFO does not block
        fd = os.open(p, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise KeyError_(f"no robot key at {p}: create it with `make key` (or set CB_ROBOT_KEY "
                        "to the run's key, e.g. runs/<run>/robot.key)") from None
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise KeyError_(f"robot key {p} is a symbolic link: refused") from None
        raise KeyError_(f"cannot read the robot key {p}: {e.strerror}") from None
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise KeyError_(f"robot key {p} is not a regular file")
        if st.st_uid != os.geteuid():
            raise KeyError_(f"robot key {p} is owned by uid {st.st_uid}, not by this user "
                            f"(uid {os.geteuid()}): refused")
        if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
            raise KeyError_(f"robot key {p} may be read by others (mode {st.st_mode & 0o777:03o}): "
                            f"chmod 600 {p}")
        try:
            text = f.read(256).decode().strip()
            key = bytes.fromhex(text)
        except (OSError, ValueError):
            key = b""
    if len(key) != KEY_LEN:
        raise KeyError_(f"robot key {p}: expected 64 hex digits (32 bytes)")
    return key


def create_key(path=None, force=False):
    """Write a fresh random key (mode 0600, created with it: never readable by others).
    Returns (path, created)."""
    p = key_path(path)
    if os.path.exists(p) and not force:
        return p, False
    os.makedirs(os.path.dirname(os.path.abspath(p)), mode=0o700, exist_ok=True)
    # O_EXCL (+ O_NOFOLLOW): a new file of our own, never an existing one or a planted
    # symlink; a random name so that nobody can plant it in advance
    tmp = "%s.%s.tmp" % (p, secrets.token_hex(8))
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
    try:
        with os.fdopen(fd, "w") as f:
            os.fchmod(f.fileno(), 0o600)
            f.write(secrets.token_hex(KEY_LEN) + "\n")
        if not force:
            os.link(tmp, p)  # fails if a key appeared meanwhile: never replace one silently
        else:
            os.replace(tmp, p)
    finally:
        if os.path.lexists(tmp):
            os.unlink(tmp)
    return p, True


def signed_bytes(msg):
    """The bytes the signature covers: the LCM encoding without the trailing sig field."""
    msg.sig = bytes(SIG_LEN)
    return msg.encode()[:-SIG_LEN]


def sign(msg, key, nonce):
    """Set msg.nonce and msg.sig (a cblcm.command); returns msg."""
    msg.nonce = int(nonce)
    msg.sig = hmac.new(key, signed_bytes(msg), hashlib.sha256).digest()
    return msg


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("what", choices=("key", "path"))
    ap.add_argument("--path", default=None)
    ap.add_argument("--force", action="store_true", help="replace an existing key")
    a = ap.parse_args(argv)
    if a.what == "path":
        print(key_path(a.path))
        return 0
    p, created = create_key(a.path, a.force)
    if created:
        print(f"key: new robot key written to {p} (mode 0600; the WBC reads it at start)")
    else:
        try:
            load_key(p)
        except KeyError_ as e:
            print(f"key: {e}", file=sys.stderr)
            return 1
        print(f"key: robot key {p} exists (use --force to replace it)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
