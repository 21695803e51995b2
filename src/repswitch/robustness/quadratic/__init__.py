"""Is ``[delta_min, delta_max]`` certified by the quadratic test (16)?  One Lyapunov matrix for both modes.

Entry point: :class:`~repswitch.robustness.quadratic.kyp.MultiplierTest` (a full-block multiplier
on the frequency response and a KYP Riccati certificate, :mod:`.riccati`; 10 unknowns at any
``N``, the default, and the one that reaches ``N = 125``).  The same question by the LMIs in
cvxpy (:mod:`.lmi`, the reference at small ``N``) and by a first-order search with primal and dual
certificates (:mod:`.firstorder`, also the switched test of Daafouz et al.).  Every certificate is
re-checked by :func:`repswitch.robustness.certificate.recheck`.
"""
