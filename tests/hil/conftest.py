import pytest

from hilrun import run_hil


@pytest.fixture(scope="session")
def push_back_run(tmp_path_factory):
    """One short push_back run, shared by test_hil.py and test_truth_grading.py (which
    evaluates doctored copies of it)."""
    return run_hil(tmp_path_factory.mktemp("pb"), "push_back")
