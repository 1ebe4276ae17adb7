"""tools/run_unit_tests.sh: a cmocka skip fails `make test` unless the test names the missing
dependency and README.md says how to get it. Built from tiny real cmocka programs."""
import os
import subprocess

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCRIPT = os.path.join(ROOT, "tools", "run_unit_tests.sh")

SRC = r"""
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <cmocka.h>
static void ok(void **s) { (void)s; assert_int_equal(1, 1); }
static void maybe_skip(void **s) { (void)s;
#ifdef NOTE
    printf("missing dependency: %s\n", NOTE);
#endif
    skip(); }
int main(void) {
    const struct CMUnitTest t[] = { cmocka_unit_test(ok), cmocka_unit_test(maybe_skip) };
    return cmocka_run_group_tests(t, NULL, NULL);
}
"""


def build(tmp_path, name, note=None):
    c = tmp_path / "t.c"
    c.write_text(SRC)
    exe = tmp_path / name
    cmd = ["gcc", "-o", str(exe), str(c), "-lcmocka"]
    if note:
        cmd.insert(1, f'-DNOTE="{note}"')
    subprocess.run(cmd, check=True)
    return str(exe)


def run(*bins):
    return subprocess.run(["bash", SCRIPT, "rel", *bins], capture_output=True, text=True, cwd=ROOT)


def test_unexplained_skip_fails(tmp_path):
    p = run(build(tmp_path, "skips"))
    assert p.returncode == 1, p.stdout + p.stderr
    assert "1 passed, 1 failed, 0 skipped" in p.stdout
    assert "without naming a missing dependency" in p.stderr


def test_skip_naming_a_dependency_the_readme_explains_is_counted(tmp_path):
    p = run(build(tmp_path, "skips_ok", note="qemu-system-x86"))  # README: test-vcan, QEMU
    assert p.returncode == 0, p.stdout + p.stderr
    assert "1 passed, 0 failed, 1 skipped" in p.stdout
    assert "missing: qemu-system-x86" in p.stdout


def test_skip_naming_an_unknown_dependency_fails(tmp_path):
    p = run(build(tmp_path, "skips_unknown", note="libfrobnicate"))
    assert p.returncode == 1, p.stdout + p.stderr
