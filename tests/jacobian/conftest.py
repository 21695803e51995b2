"""Fixtures of the two-axis tests: the paper's design at ``N = 15`` (Fig. 8) and at the smallest ``N = 7``."""
import pytest

from repswitch.design import ControllerDesign


@pytest.fixture(scope="module")
def design15():
    return ControllerDesign.paper(15, 4.0)


@pytest.fixture(scope="module")
def design7():
    return ControllerDesign.paper(7, 4.0)
