"""Constraint generation on graphs with many edges (repswitch.robustness.dwell.lazy).

References: the per-edge margins against ``eigvalsh`` on conditions rebuilt with ``matrix_power``
and against :func:`repswitch.robustness.certificate.recheck`.
"""
import numpy as np
import pytest

from repswitch.robustness.certificate import recheck
from repswitch.robustness.dwell.graphs import cycles_graph
from repswitch.robustness.dwell.lazy import edge_margins
from repswitch.robustness.dwell.lyapunov import Powers, rounding_floor


def test_edge_margins_are_recheck_on_rebuilt_conditions(input15, rebuilt_conditions):
    g = cycles_graph(15, am=5, bm=4, co=3, cc=3, f=2)
    rng = np.random.default_rng(3)
    Ps = []
    for _ in range(g.K):
        X = rng.standard_normal((input15.n, input15.n))
        Ps.append(X @ X.T + input15.n * np.eye(input15.n))
    conds = rebuilt_conditions(g, input15, -0.3)
    margins, nodes, floor = edge_margins(Ps, Powers(input15.at(-0.3)).word, list(g.edges))
    scale = np.mean([np.trace(P) / P.shape[0] for P in Ps])
    per_edge = [np.linalg.eigvalsh(Ps[i] - M.T @ Ps[j] @ M)[0] / scale for i, M, j in conds]
    np.testing.assert_allclose(margins, per_edge, rtol=1e-9, atol=1e-9 * np.max(np.abs(per_edge)))
    assert min(margins.min(), nodes) == pytest.approx(recheck(Ps, conds), rel=1e-9)
    assert floor >= rounding_floor(Ps, conds)      # Frobenius norms: never a lower floor
