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
from __future__ import annotations

import importlib

#: Where each name of ``__all__`` is defined.  They are imported on first use (PEP 562), so that
#: importing :mod:`repswitch.design` (which needs :mod:`.polytope` only) does not load cvxpy.
_EXPORTS = {
    **dict.fromkeys(("CERTIFIED", "DEFAULT_MARGIN", "INCONCLUSIVE", "NOT_CERTIFIED", "LyapunovResult", "recheck"),
                    "certificate"),
    "constant_interval": "dwell.continuation",
    "FrozenDwellTest": "dwell.lyapunov",
    "TimeVaryingDwellTest": "dwell.lyapunov",
    **dict.fromkeys(("SearchResult", "bisection_search", "linear_search", "search_interval"), "maps.search"),
    "AffineModes": "polytope",
    "loop_polytope": "polytope",
    "FirstOrderTest": "quadratic.firstorder",
    "MultiplierTest": "quadratic.kyp",
    "LMITest": "quadratic.lmi",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
