"""Fixtures shared by the tests: the paper's plant and PRCs, copies of ``data/`` and a tampered
trace, breathing-like increments for the predictors, the hypothesis profile, and the
``xdist_group`` that keeps the executed notebooks on one pytest-xdist worker.

One BLAS thread per process, as ``make`` sets it (before numpy is imported, and inherited by the
xdist workers and the notebook kernels): the pinned numbers of the tests are those of the locked
environment with one thread, and two workers with threaded BLAS on two cores are much slower.
"""
import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import shutil  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

from repswitch.filters import paper_q, unit_q
from repswitch.plants import endoscope_axis
from repswitch.prc import RepetitiveController


@pytest.fixture
def axis():
    return endoscope_axis()


@pytest.fixture(params=[15, 125], ids=["N15", "N125"])
def prc_paper(request):
    return RepetitiveController(endoscope_axis(), request.param, paper_q())


@pytest.fixture
def prc125():
    return RepetitiveController(endoscope_axis(), 125, paper_q())


@pytest.fixture
def prc_unit125():
    return RepetitiveController(endoscope_axis(), 125, unit_q())


# hypothesis (tests/test_properties.py): derandomised, so that every run draws the same examples
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.load_profile("ci")


def _without_times(obj):
    """``obj`` without its wall-clock fields (any key containing ``seconds``), recursively."""
    if isinstance(obj, dict):
        return {k: _without_times(v) for k, v in obj.items() if "seconds" not in k}
    if isinstance(obj, list):
        return [_without_times(v) for v in obj]
    return obj


@pytest.fixture
def without_times():
    """The rows of a run without their wall-clock fields: what two runs of the same computation share."""
    return _without_times


def pytest_collection_modifyitems(items):
    """Every test of the session fixture ``executed`` (tests/book/test_notebooks.py: the notebooks run
    with their fast parameters) in one ``xdist_group``, collected first: with ``-n 2 --dist
    loadgroup`` (``make test``) they go to one worker as soon as the run starts, so the notebooks
    are executed once per run, not once per worker, while the other worker takes the other tests."""
    for item in items:
        if "executed" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("executed-notebooks"))
    items.sort(key=lambda item: "executed" not in getattr(item, "fixturenames", ()))   # stable: order kept otherwise


def _copy_data(folder):
    """Writable copies of every file of ``data/`` in ``folder`` (returned)."""
    from repswitch.io.paths import data_dir

    for p in data_dir().iterdir():
        shutil.copy(p, folder / p.name)
        (folder / p.name).chmod(0o644)
    return folder


@pytest.fixture
def data_stamps():
    """A function giving ``{name: (size, mtime_ns, inode)}`` of every file of the checkout's ``data/``:
    a write, a replacement, an addition or a removal changes it (a check per test without hashing
    the folder's 10 MB each time)."""
    from repswitch.io.paths import data_dir

    root = data_dir()

    def stamps():
        return {str(p.relative_to(root)): (st.st_size, st.st_mtime_ns, st.st_ino)
                for p in sorted(root.rglob("*")) if p.is_file() for st in (p.stat(),)}
    return stamps


def _change_one_digit(path):
    """Change the last digit of the second column on line 101 of the CSV ``path`` (a tampered trace)."""
    lines = path.read_text().splitlines(keepends=True)
    cells = lines[100].split(",")
    last = cells[1].rstrip()[-1]
    cells[1] = cells[1][:-1] + ("1" if last != "1" else "2")
    lines[100] = ",".join(cells)
    path.write_text("".join(lines))


@pytest.fixture
def copy_data():
    """``copy_data(folder)``: writable copies of the files of ``data/`` (MANIFEST included) in ``folder``."""
    return _copy_data


@pytest.fixture
def change_one_digit():
    """``change_one_digit(path)``: one digit of a recorded trace's CSV changed in place."""
    return _change_one_digit


def _breathing_increments(n=2500, runs=1, seed=0):
    """Increments of breathing-like motion with noise, and event masks (about 6 % events, in bursts)."""
    from repswitch.studies.breathing import synthetic_breathing

    rng = np.random.default_rng(seed)
    d = synthetic_breathing(0.1, n * 0.04)
    v = np.array([np.r_[0.0, np.diff(d)] * (1 + 0.2 * i) + rng.normal(0, 0.7, d.size) for i in range(runs)])
    learn = np.ones(v.shape, dtype=bool)
    for i in range(runs):
        for k in rng.integers(0, n - 20, size=n // 150):
            learn[i, k:k + rng.integers(1, 15)] = False
    return v, learn


@pytest.fixture
def breathing_increments():
    """``breathing_increments(n=2500, runs=1, seed=0) -> (v, learn)``: ``runs`` rows of ``n`` increments
    of breathing-like motion with noise, and masks that are False during events (about 6 %, in bursts)."""
    return _breathing_increments
