"""Where does the loop certainly go unstable?  Outer (destabilising) bounds on ``delta``.

* :mod:`.spectral` — per-mode stability intervals from the spectral radius of ``A_i(delta)``
  (frozen switch; a necessary condition);
* :mod:`.falsify` — switching sequences whose product has spectral radius above one, for arbitrary
  switching or restricted to the switching law's signals (closed runs of at least ``N`` samples).

Entry points: :func:`~repswitch.robustness.bounds.spectral.mode_intervals` (each mode frozen),
:func:`~repswitch.robustness.bounds.falsify.falsification_interval` (arbitrary switching) and
:func:`~repswitch.robustness.bounds.falsify.dwell_falsification_bound` (the law's signals).
"""
