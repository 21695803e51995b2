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
