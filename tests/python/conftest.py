"""Shared fixtures of the Python package's tests (run by CTest, tests/python/CMakeLists.txt).

The environment tells where things are: PYTHONPATH holds <build>/python, VVC_SHARED_DATA
the reference data (MATPOWER cases and results), VVC_SOURCE_DIR the checkout and
VVC_BIN_DIR the build's programs.
"""

import os
import pathlib
import sys
import threading
import time

import pytest


def _dir(variable, fallback):
    path = pathlib.Path(os.environ.get(variable) or fallback)
    if not path.is_dir():
        pytest.fail(f"{variable}: {path} is not a directory (run the tests through CTest)")
    return path


@pytest.fixture(scope="session")
def shared_data():
    here = pathlib.Path(__file__).resolve().parent
    return _dir("VVC_SHARED_DATA", here.parents[2] / "shared" / "data")


@pytest.fixture(scope="session")
def source_dir():
    return _dir("VVC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2])


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory):
    """A reference-action cache for the whole session (each test file is its own session)."""
    return str(tmp_path_factory.mktemp("refcache"))


def python_progress_during(work):
    """How many times another Python thread ran while `work()` ran in this one.

    The switch interval is made huge, so a thread holding the GIL keeps it: the
    other thread (which sleeps, GIL released, 0.1 ms at every iteration) only
    runs while `work` has released it. 0 if C++ held the GIL, hundreds if not;
    give `work` a few tenths of a second so that a loaded machine schedules
    the other thread at all.
    """
    count = [0]
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            count[0] += 1
            time.sleep(1e-4)

    old = sys.getswitchinterval()
    sys.setswitchinterval(30.0)
    t = threading.Thread(target=spin)
    try:
        t.start()
        time.sleep(0.01)
        before = count[0]
        work()
        during = count[0] - before
    finally:
        stop.set()
        sys.setswitchinterval(old)
        t.join()
    return during
