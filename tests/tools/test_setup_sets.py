"""Issue 16: every suite's packages are in place before it runs. A test that needs a package
from one of tools/setup.sh's extra sets names the set (`CB_SETUP_EXTRA=<set>` in its message);
the make target that runs it must depend on that set's stamp, and `make test` must install the
set before its first suite. This checks the rule over the whole tree, so a new test that needs
a new set fails here instead of on a fresh machine."""
import os
import re
import subprocess

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def make_var(name, *args):
    p = subprocess.run(["make", "--no-print-directory", "-s", *args, f"print-{name}"], cwd=ROOT,
                       capture_output=True, text=True, check=True)
    return p.stdout.split()


def setup_sets():
    s = open(os.path.join(ROOT, "tools", "setup.sh")).read()
    return set(re.findall(r'^\s*\*(\w+)\*\)', s, re.M))


def sets_named_by(folder, exts=(".py",)):
    named = {}
    for dp, _, fs in os.walk(os.path.join(ROOT, folder)):
        for f in fs:
            if f.endswith(exts) and f != os.path.basename(__file__):
                txt = open(os.path.join(dp, f), errors="replace").read()
                for m in re.findall(r"CB_SETUP_EXTRA=(\w+)", txt):
                    named.setdefault(m, []).append(os.path.relpath(os.path.join(dp, f), ROOT))
    return named


def test_every_set_a_pytest_names_is_installed_before_pytest():
    known = setup_sets()
    assert {"mcu", "viz", "fuzz", "vcan", "spy"} <= known, known
    pytest_sets = set(make_var("PYTEST_SETS"))
    for s, files in sets_named_by("tests").items():
        assert s in known, (s, files)  # a set setup.sh does not have
        assert s in pytest_sets, f"{files} need CB_SETUP_EXTRA={s}: add it to PYTEST_SETS"


def test_make_test_installs_every_suite_set_first():
    sets = set(make_var("TEST_SETS"))
    assert set(make_var("PYTEST_SETS")) <= sets
    assert {"mcu", "fuzz", "vcan"} <= sets  # test-mcu, fuzz-smoke, test-vcan
    assert "vcan" not in make_var("TEST_SETS", "VCAN=0")
    # `make -n test` from a tree without the stamps: the combined install is the first recipe
    stamp = make_var("STAMP_TEST")[0]
    p = subprocess.run(["make", "--no-print-directory", "-n", "-W", "tools/setup.sh", "test"],
                       cwd=ROOT, capture_output=True, text=True)
    lines = [ln for ln in p.stdout.splitlines() if ln.strip()]
    first_suite = next(i for i, ln in enumerate(lines) if "VARIANT=rel all" in ln)
    install = next(i for i, ln in enumerate(lines) if ln.startswith("CB_SETUP_EXTRA=\""))
    assert install < first_suite, lines[:8]
    for s in sets:
        assert f"{s}" in lines[install], lines[install]
    assert stamp.startswith("build/.setup-test-")


def test_each_suite_target_depends_on_its_sets():
    # `make -n -W tools/setup.sh T` remakes T's stale stamps: their setup.sh calls show up
    for target, needed in [("test-mcu", {"mcu"}), ("test-vcan", {"vcan"}),
                           ("pytest", set(make_var("PYTEST_SETS")))]:
        p = subprocess.run(["make", "--no-print-directory", "-n", "-W", "tools/setup.sh", target],
                           cwd=ROOT, capture_output=True, text=True)
        got = set(re.findall(r"^CB_SETUP_EXTRA=(\w+) bash tools/setup.sh", p.stdout, re.M))
        assert needed <= got, (target, got, p.stdout[:2000])
