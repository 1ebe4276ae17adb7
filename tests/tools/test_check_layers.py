"""The layering check of `make lint` (tools/lint/check_layers.py, tools/lint/layers.txt):
the tree keeps it, and an include that crosses a layer the wrong way fails it."""
import os
import shutil
import subprocess
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CHECK = os.path.join(ROOT, "tools", "lint", "check_layers.py")
LAYERS = os.path.join(ROOT, "tools", "lint", "layers.txt")


def run(*args):
    return subprocess.run([sys.executable, CHECK, *args], capture_output=True, text=True,
                          timeout=60)


def plant(tmp_path, rel, text):
    p = tmp_path / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)


def tree(tmp_path):
    """A copy of the real firmware/ and hil/ C files (and the generated headers, if built)."""
    keep = shutil.ignore_patterns("*.mk", "*.json", "*.ld", "*.py", "*.md", "*.yaml")
    for d in ("firmware", "hil"):
        shutil.copytree(os.path.join(ROOT, d), tmp_path / d, ignore=keep)


def test_the_tree_keeps_its_layers():
    r = run()
    assert r.returncode == 0, r.stderr
    assert "every include keeps the layering" in r.stdout


def test_a_core_including_the_port_fails(tmp_path):
    tree(tmp_path)
    plant(tmp_path, "firmware/wbc/planted.c", '#include "port/cb_can_port.h"\n')
    r = run("--root", str(tmp_path), "--layers", LAYERS)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "firmware/wbc/planted.c:1: firmware/wbc may not include firmware/port" in r.stderr


def test_the_port_including_a_core_fails(tmp_path):
    tree(tmp_path)
    plant(tmp_path, "firmware/port/mcu/planted.c", '#include "../../wbc/wbc.h"\n')
    r = run("--root", str(tmp_path), "--layers", LAYERS)
    assert r.returncode == 1
    assert "firmware/port may not include firmware/wbc" in r.stderr


def test_the_allowed_direction_passes(tmp_path):
    tree(tmp_path)
    plant(tmp_path, "firmware/wbc_board/planted.c",
          '#include "port/cb_board_wbc.h"\n#include "wbc/wbc.h"\n#include "cb_status.h"\n')
    r = run("--root", str(tmp_path), "--layers", LAYERS)
    assert r.returncode == 0, r.stderr


def test_an_include_that_resolves_nowhere_fails(tmp_path):
    tree(tmp_path)
    plant(tmp_path, "firmware/can/planted.c", '#include "no/such.h"\n')
    r = run("--root", str(tmp_path), "--layers", LAYERS)
    assert r.returncode == 1 and "not found" in r.stderr
