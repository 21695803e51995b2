"""Is the loop stable under the switching law's own signals?  Dwell-time certificates (beyond §III-B).

The switching law closes the switch for at least ``N`` samples, so it cannot switch arbitrarily;
graph Lyapunov functions on products of mode powers certify exactly its signals.  Entry points:
:class:`FrozenDwellTest` for one constant ``delta`` and, for a whole row (how far each side is
certified, beside its destabilising bound), :func:`repswitch.robustness.maps.dwell.dwell_gain_row`.

* :mod:`.graphs` — which signals a certificate covers: the graphs (Geromel-Colaneri, runs,
  cycles, clock) and their conditions (D1);
* :mod:`.lyapunov` — the tests: one constant ``delta`` (:class:`FrozenDwellTest`) and a
  ``delta`` varying in an interval (:class:`TimeVaryingDwellTest`), with the re-check of every
  certificate;
* :mod:`.barrier`, :mod:`.interior`, :mod:`.lazy` — the solvers: a barrier method with
  matrix-free Newton steps, interior point for small loops, constraint generation for graphs with
  thousands of edges;
* :mod:`.extended` — the re-check of a certificate with its conditions formed in ``longdouble``;
* :mod:`.continuation` — how far every constant ``delta`` is certified beyond a certified
  interval: one-sided walks by pieces of a frozen certificate, pieces of (16), or interpolated
  frozen certificates;
* :mod:`.path` — the Taylor bounds that prove an interval between two interpolated frozen
  certificates.
"""
from .lyapunov import FrozenDwellTest, TimeVaryingDwellTest

__all__ = ["FrozenDwellTest", "TimeVaryingDwellTest"]
