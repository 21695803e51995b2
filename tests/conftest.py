import pytest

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
from hypothesis import settings as _hypothesis_settings  # noqa: E402

_hypothesis_settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
_hypothesis_settings.load_profile("ci")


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
    """Every test of the session fixture ``executed`` (tests/test_notebooks.py: the notebooks run
    with their fast parameters) in one ``xdist_group``: with ``-n 2 --dist loadgroup`` (``make
    test``) they go to one worker, so the notebooks are executed once per run, not once per worker."""
    for item in items:
        if "executed" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("executed-notebooks"))
