"""Fixtures of the robustness tests: the ``N = 15``, ``C = 4`` loops, the real design's ``N = 125`` loop and its
multiplier test, the independent references that rebuild and re-check the conditions of a certificate, a fake
test of a known certified region, the quadratic sides of the ``N = 8`` dwell rows, one coarse ``N = 8`` dwell row
(serial and as a cached task)
and one dwell map with a path phase."""
import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.robustness import loop_polytope
from repswitch.robustness.certificate import CERTIFIED, NOT_CERTIFIED, LyapunovResult


@pytest.fixture(scope="session")
def output15():
    """``N = 15``, ``C = 4``, the gain error at the plant output (the paper's Fig. 8 loop)."""
    return loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="output")


@pytest.fixture(scope="session")
def input15():
    """``N = 15``, ``C = 4``, the gain error at the plant input."""
    return loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="input")


@pytest.fixture(scope="session")
def output125():
    """``N = 125``, ``C = 4``, the gain error at the plant output: the real design's loop (260 states).  Its tests
    (quadratic/test_kyp.py, refute/test_multiplier.py) share the ``xdist_group`` "loops-n125", so that it and
    ``out125_test`` are built once a run."""
    return loop_polytope(ControllerDesign.paper(125, 4.0), gain_at="output")


@pytest.fixture(scope="session")
def out125_test(output125):
    """:class:`~repswitch.robustness.quadratic.kyp.MultiplierTest` of ``output125`` (its frequency response, a
    second to build): the stored ``N = 125`` row is certified again with it, the refutations read its LFT and
    frequency grid."""
    from repswitch.robustness.quadratic.kyp import MultiplierTest

    return MultiplierTest(output125)


@pytest.fixture(scope="session")
def input8():
    """``N = 8``, ``C = 4``, the gain error at the plant input: a smaller loop of the same design law."""
    return loop_polytope(ControllerDesign.paper(8, 4.0), gain_at="input")


def _rebuilt_conditions(graph, modes, delta):
    """The graph's conditions ``(i, M_w, j)`` from scratch (``matrix_power``), independent of the package."""
    mats = modes.at(delta)
    out = []
    for e in graph.edges:
        M = np.eye(modes.n)
        for m, k in e.runs:
            M = np.linalg.matrix_power(mats[m], k) @ M
        out.append((e.source, M, e.target))
    return out


def _eig_margin(Ps, conditions):
    """Smallest eigenvalue over mean eigenvalue, by ``eigvalsh`` (as ``certificate.recheck``, written out)."""
    scale = np.mean([np.trace(P) / P.shape[0] for P in Ps])
    worst = min(np.linalg.eigvalsh(P)[0] for P in Ps)
    for i, M, j in conditions:
        F = Ps[i] - M.T @ Ps[j] @ M
        worst = min(worst, np.linalg.eigvalsh(0.5 * (F + F.T))[0])
    return worst / scale


@pytest.fixture(scope="session")
def rebuilt_conditions():
    """``rebuilt_conditions(graph, modes, delta)``: the conditions of ``graph`` rebuilt with ``matrix_power``."""
    return _rebuilt_conditions


@pytest.fixture(scope="session")
def eig_margin():
    """``eig_margin(Ps, conditions)``: the normalised margin by ``eigvalsh``, written out."""
    return _eig_margin


def _region_test(lo_limit, hi_limit, width):
    """Fake test: certified iff lo >= lo_limit, hi <= hi_limit and hi - lo <= width."""
    def test(lo, hi):
        m = min(lo - lo_limit, hi_limit - hi, width - (hi - lo))
        verdict = CERTIFIED if m >= 0 else NOT_CERTIFIED
        return LyapunovResult(verdict, 1e-6, m, m, "fake", "optimal", [], 0.0, (lo, hi))
    return test


@pytest.fixture(scope="session")
def region_test():
    """``region_test(lo_limit, hi_limit, width)``: a fake test (a callable ``(lo, hi)`` ->
    :class:`~repswitch.robustness.certificate.LyapunovResult`) certifying exactly the intervals with
    ``lo >= lo_limit``, ``hi <= hi_limit`` and ``hi - lo <= width``, its margin the smallest slack."""
    return _region_test


@pytest.fixture(scope="session")
def sides8():
    """:func:`~repswitch.robustness.maps.dwell.quadratic_sides` of ``N = 8``, ``C = 4`` at ``tol = 0.01``
    without a record hook, as the dwell rows of ``N = 8`` start from it (read by the tests, never changed)."""
    from repswitch.robustness.maps.dwell import quadratic_sides

    return quadratic_sides(ControllerDesign.paper(8, 4.0), tol=0.01)


#: N = 8, C = 4, the Geromel-Colaneri graph and coarse pieces: a small, fast dwell row
COARSE8 = {"form": "gc", "h_min": 0.05, "tol": 0.01}


@pytest.fixture(scope="session")
def dwell_row8():
    """:func:`~repswitch.robustness.maps.dwell.dwell_gain_row` of ``N = 8``, ``C = 4`` with the settings
    ``COARSE8`` and the default start, ``"pieces"`` (read by the tests, never changed).  Its tests
    (maps/test_dwell.py, maps/test_distributed.py) share the ``xdist_group`` "dwell-rows-n8", so that it
    is computed once a run."""
    from repswitch.robustness.maps.dwell import DwellSettings, dwell_gain_row

    return dwell_gain_row(ControllerDesign.paper(8, 4.0), DwellSettings(**COARSE8))


@pytest.fixture(scope="session")
def dwell_tasks8(tmp_path_factory):
    """The row of ``dwell_row8`` as a cached task of :func:`~repswitch.robustness.maps.distributed.run_dwell_grid` in
    this process, with the dwell given (``dwell=8``, as ``repswitch lmi-map --test dwell --N 8`` sets it): the
    run and its cache folder (read by the tests, never changed: a test that writes copies it).  Its tests
    (maps/test_distributed.py, maps/test_dwell.py) share the ``xdist_group`` "dwell-rows-n8"."""
    from repswitch.robustness.maps import distributed as dist
    from repswitch.robustness.maps.dwell import DwellSettings

    cache = tmp_path_factory.mktemp("dwell-tasks8")
    run = dist.run_dwell_grid(ControllerDesign.paper(8), [8], [4.0], DwellSettings(dwell=8, **COARSE8), cache=cache,
                              progress=False)
    return run, cache


@pytest.fixture(scope="session")
def path_map8(tmp_path_factory):
    """The JSON of ``repswitch lmi-map --test dwell`` at N = 8, C = 8.5 (gc graph, pieces of (16) to
    ``--h-min 1e-3``, ``--tol 0.01``, then ``--dwell-path gc``): one row (``gains[0]``) whose sides end
    in a path phase of interpolated gc certificates.  Its tests (maps/test_dwell.py,
    dwell/test_stored.py) share the ``xdist_group`` "dwell-path-n8", so that it is computed once a run."""
    import json

    from repswitch.cli import main

    out = tmp_path_factory.mktemp("path-map8") / "path.json"
    assert main(["lmi-map", "--test", "dwell", "--N", "8", "--gains", "8.5", "--dwell-form", "gc", "--h-min", "1e-3",
                 "--tol", "0.01", "--dwell-path", "gc", "--json", str(out)]) == 0
    return json.loads(out.read_text())
