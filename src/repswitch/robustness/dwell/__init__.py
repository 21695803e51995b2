"""Is the loop stable under the switching law's own signals?  Dwell-time certificates (beyond §III-B).

The switching law closes the switch for at least ``N`` samples, so it cannot switch arbitrarily;
graph Lyapunov functions on products of mode powers certify exactly its signals.

* :mod:`.lyapunov` — the graphs, the frozen (constant ``delta``, :class:`FrozenDwellTest`) and
  time-varying (:class:`TimeVaryingDwellTest`) tests;
* :mod:`.barrier`, :mod:`.interior`, :mod:`.lazy` — the solvers: a barrier method with
  matrix-free Newton steps, interior point for small loops, constraint generation for graphs with
  thousands of edges;
* :mod:`.extended` — the re-check of a certificate with its conditions formed in ``longdouble``;
* :mod:`.continuation`, :mod:`.path` — one-sided walks that extend a certified interval of
  constant ``delta`` (pieces of (16), intervals between interpolated frozen certificates).
"""
from .lyapunov import FrozenDwellTest, TimeVaryingDwellTest

__all__ = ["FrozenDwellTest", "TimeVaryingDwellTest"]
