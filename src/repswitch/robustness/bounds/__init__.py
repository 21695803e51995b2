"""Where does the loop certainly go unstable?  Outer (destabilising) bounds on ``delta``.

* :mod:`.spectral` — per-mode stability intervals from the spectral radius of ``A_i(delta)``
  (frozen switch; a necessary condition);
* :mod:`.falsify` — switching sequences whose product has spectral radius above one, for arbitrary
  switching or restricted to the switching law's signals (closed runs of at least ``N`` samples).
"""
