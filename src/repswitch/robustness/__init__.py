"""Robust stability of the uncertain switched loop, paper §III-B and Fig. 8.

The gain error ``delta`` of ``P = (1 + delta) P̂`` (eq. (21)) enters both switch modes affinely,
``A_i(delta) = A_i0 + delta A_id``; every question below is asked of that polytope.

===========================================================  ==========================================
question                                                     where
===========================================================  ==========================================
the loop as a polytope of matrices                           :mod:`.polytope` (:func:`loop_polytope`)
a verdict, and its independent ``eigvalsh`` re-check         :mod:`.certificate` (+ :mod:`.conditions`)
is ``[delta_min, delta_max]`` certified by (16)?             :mod:`.quadratic` (:class:`MultiplierTest`)
can (16) be *refuted* there (a checked dual)?                :mod:`.refute`
where does the loop certainly go unstable?                   :mod:`.bounds` (spectral, falsification)
is it stable under the switching law's own signals?          :mod:`.dwell` (:class:`FrozenDwellTest`)
the Fig. 8 map over gains, the region, the dwell bounds      :mod:`.maps` (``region.gain_map``)
===========================================================  ==========================================
"""
from .certificate import CERTIFIED, DEFAULT_MARGIN, INCONCLUSIVE, NOT_CERTIFIED, LyapunovResult, recheck
from .dwell.continuation import constant_interval
from .dwell.lyapunov import FrozenDwellTest, TimeVaryingDwellTest
from .maps.search import SearchResult, bisection_search, linear_search, search_interval
from .polytope import AffineModes, loop_polytope
from .quadratic.firstorder import FirstOrderTest
from .quadratic.kyp import MultiplierTest
from .quadratic.lmi import LMITest

__all__ = ["CERTIFIED", "INCONCLUSIVE", "NOT_CERTIFIED", "LyapunovResult", "recheck", "FirstOrderTest", "MultiplierTest",
           "DEFAULT_MARGIN", "LMITest", "AffineModes", "loop_polytope", "SearchResult", "bisection_search",
           "linear_search", "search_interval", "FrozenDwellTest", "TimeVaryingDwellTest", "constant_interval"]
