import shutil

import pytest

from hilrun import run_hil


@pytest.fixture(scope="session")
def push_back_run(tmp_path_factory):
    """One short push_back run, shared by test_hil.py and test_truth_grading.py (which
    evaluates doctored copies of it)."""
    return run_hil(tmp_path_factory.mktemp("pb"), "push_back")


@pytest.fixture
def run_copy(push_back_run, tmp_path):
    """A writable copy of the shared push_back run, for tests that doctor its records."""
    p, d = push_back_run
    assert p.returncode == 0, p.stdout + p.stderr
    dst = tmp_path / "doctored"
    shutil.copytree(d, dst)
    return dst
