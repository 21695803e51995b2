"""Can a Lyapunov test be refuted?  Dual (infeasibility) certificates, checked by ``numpy`` alone.

* :mod:`.certificate` — the dual certificate of a graph Lyapunov problem and its check without
  the solver (:func:`~repswitch.robustness.refute.certificate.dual_bound`, :func:`~repswitch.robustness.refute.certificate.check_multiplier_refutation`);
* :mod:`.multiplier` — refutations of (16) through the multiplier test's dual: a few frequencies
  and weights (entry point :func:`~repswitch.robustness.refute.multiplier.refute_quadratic`).

A refutation says the *test* cannot certify; where the loop really goes unstable is
:mod:`repswitch.robustness.bounds`.
"""
