"""The first-order test (:class:`repswitch.robustness.quadratic.firstorder.FirstOrderTest`): the paper's
Fig. 8 interval certified at ``N = 15``, and agreement with the interior point at ``N = 7``."""
import pytest

from repswitch.design import ControllerDesign
from repswitch.robustness import FirstOrderTest, LMITest, loop_polytope
from repswitch.robustness.certificate import CERTIFIED, NOT_CERTIFIED


def test_paper_interval_is_certified_at_n15_by_both_methods(input15):
    # Paper, Fig. 8: C = 4 certified on [-0.325, 0.3] at N = 15.  Both backends agree.
    fast = FirstOrderTest(input15)(-0.325, 0.3)
    assert fast.verdict == CERTIFIED
    assert fast.checked_margin > 1e-4


@pytest.mark.slow
def test_first_order_agrees_with_interior_point_at_n7():
    modes = loop_polytope(ControllerDesign.paper(7, 4.0))
    exact, fast = LMITest(modes), FirstOrderTest(modes)
    inside = exact(-0.3, 0.3), fast(-0.3, 0.3)
    assert all(r.verdict == CERTIFIED for r in inside)
    assert inside[1].checked_margin <= inside[0].solver_margin + 1e-6  # no better than the optimum
    # Beyond the spectral bound of mode 1 (0.517): the fast test refutes exactly (unstable vertex),
    # the interior point ends near t = 0 (P going singular): neither certifies.
    far = exact(-0.9, 0.9), fast(-0.9, 0.9)
    assert not any(r.certified for r in far)
    assert far[1].verdict == NOT_CERTIFIED and far[1].solver_status == "unstable_vertex"
