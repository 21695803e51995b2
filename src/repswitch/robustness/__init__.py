"""Robust stability of the uncertain switched loop, paper §III-B and Fig. 8.

* :mod:`.polytope` — ``A_i(delta) = A_i0 + delta A_id``, vertices, Lyapunov state scaling;
* :mod:`.conditions` — the inequalities of the quadratic test (16) and of the switched
  (mode-dependent) test of Daafouz, Riedinger and Iung (2002);
* :mod:`.certificate` — verdicts and the independent ``eigvalsh`` re-check (:mod:`.extended`:
  the same with the conditions formed in ``longdouble``, for margins within double's floor);
* :mod:`.kyp` — the quadratic test (16) by a full-block multiplier on the frequency response
  and a KYP Riccati certificate (10 unknowns at any ``N``: the default, and the one that
  reaches ``N = 125``);
* :mod:`.multiplier_dual` — refutations of (16): the multiplier test's dual, a few frequencies
  and weights that :mod:`.refute` checks with ``numpy`` (decides (16) at ``N = 125``);
* :mod:`.lmi` — the LMIs in cvxpy (reference, small ``N``);
* :mod:`.firstorder` — a fast common-Lyapunov search with primal and dual certificates;
* :mod:`.piecewise` — certificates per sub-interval for a constant ``delta`` (vertex-dependent);
* :mod:`.search` — the paper's linear search and a bisection on the same path;
* :mod:`.region` — Fig. 8 map over gains and the certified region of the plane;
* :mod:`.spectral` — exact per-mode stability intervals (necessary);
* :mod:`.falsify` — destabilising switching sequences (outer bounds), also restricted to the
  signals of the switching law (closed runs of at least ``N`` samples);
* :mod:`.dwell` — certificates under the switching law's dwell time (graph Lyapunov functions
  with products of mode powers, constant and time-varying ``delta``), solved by the barrier
  method of :mod:`.graphlmi` (graphs with thousands of edges by constraint generation,
  :mod:`.lazygraph`); :mod:`.constpath` — intervals of constant ``delta`` between frozen
  certificates whose matrices are interpolated; :mod:`.dwellmap` — certified and destabilising
  bounds per gain.
"""
from .certificate import CERTIFIED, INCONCLUSIVE, NOT_CERTIFIED, LyapunovResult, recheck
from .dwell import FrozenDwellTest, TimeVaryingDwellTest, constant_interval
from .firstorder import FirstOrderTest
from .kyp import MultiplierTest
from .certificate import DEFAULT_MARGIN
from .lmi import LMITest
from .polytope import AffineModes, loop_polytope
from .search import SearchResult, bisection_search, linear_search, search_interval

__all__ = ["CERTIFIED", "INCONCLUSIVE", "NOT_CERTIFIED", "LyapunovResult", "recheck", "FirstOrderTest", "MultiplierTest",
           "DEFAULT_MARGIN", "LMITest", "AffineModes", "loop_polytope", "SearchResult", "bisection_search",
           "linear_search", "search_interval", "FrozenDwellTest", "TimeVaryingDwellTest", "constant_interval"]
