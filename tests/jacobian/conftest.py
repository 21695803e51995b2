"""Fixtures of the two-axis tests: the paper's design at ``N = 15`` (Fig. 8) and at the smallest ``N = 7``, and the
quadratic test of the ``N = 7`` loop built once (its affine form), with a coarse polygon and a short budget."""
import pytest

from repswitch.design import ControllerDesign
from repswitch.jacobian.certificate import JacobianQuadraticTest

#: A coarse polygon (excess 1e-2) and a short first-order budget: small problems deciding the same questions.
FAST = {"tol": 1e-2, "rounds": 3, "max_iter": 30}


@pytest.fixture(scope="session")
def design15():
    return ControllerDesign.paper(15, 4.0)


@pytest.fixture(scope="session")
def design7():
    return ControllerDesign.paper(7, 4.0)


@pytest.fixture(scope="session")
def fast():
    """The options of :data:`FAST` for a test built anew."""
    return dict(FAST)


@pytest.fixture(scope="session")
def quadratic7(design7):
    """The quadratic test (16) of the ``N = 7`` two-axis loop, common law, ``M`` at the plant input."""
    return JacobianQuadraticTest(design7, **FAST)
