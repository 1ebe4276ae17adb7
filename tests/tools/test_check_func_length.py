"""`make lint`'s function-length check (tools/lint/check_func_length.py): the firmware keeps
every function within 150 lines, and a longer one fails the check."""
import os
import subprocess
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CHECK = os.path.join(ROOT, "tools", "lint", "check_func_length.py")


def run(*args):
    return subprocess.run([sys.executable, CHECK, *args], capture_output=True, text=True,
                          timeout=60, cwd=ROOT)


def test_the_firmware_keeps_the_limit():
    r = run("--max", "150", "firmware", "hil/operator")
    assert r.returncode == 0, r.stderr


def test_a_long_function_fails_and_is_measured(tmp_path):
    body = "".join(f"    x += {i};\n" for i in range(160))
    (tmp_path / "long.c").write_text(
        "static int short_one(int x)\n{\n    return x;\n}\n\n"
        "int long_one(int x,\n             int y)\n{\n" + body + "    return x + y;\n}\n")
    r = run("--max", "150", str(tmp_path))
    assert r.returncode == 1
    # signature (2 lines) + { + 160 + return + } = 165
    assert "long_one is 165 lines (> 150)" in r.stderr
    assert "short_one" not in r.stderr
