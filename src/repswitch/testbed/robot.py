"""Actuation of the test bed: decoupling by the estimated Jacobian, joint drives, true Jacobian.

The controller of each image axis outputs a feature velocity ``U`` (px/s).  As in
§III-A, eqs. (12)-(13), the pair ``(U_x, U_y)`` is turned into joint velocity
references with the inverse of the *estimated* Jacobian ``Ĵ`` (px/rad), so the
open loop is ``J Ĵ^-1 Ts z^-4 / (1 - z^-1)``: with ``J = Ĵ`` two decoupled axes
(13); otherwise axis ``i`` sees the gain error ``delta_i = (J Ĵ^-1)_ii - 1`` of
eq. (21) and a cross-coupling from the other axis.

Each joint drive tracks its velocity reference with a first-order lag (time constant
``tau``, i.e. a bandwidth of ``1 / (2 pi tau)`` Hz) after saturation at ``±v_max``.
The reference is held over each frame (zero-order hold), so the joint motion over a
frame is integrated exactly.
"""
from __future__ import annotations

import numpy as np

from .._validate import check_positive

__all__ = ["check_jacobian", "coupling", "JointDrives"]


def check_jacobian(J, name: str) -> np.ndarray:
    """A finite, invertible 2x2 image Jacobian in px/rad."""
    J = np.asarray(J, dtype=float)
    if J.shape != (2, 2) or not np.all(np.isfinite(J)):
        raise ValueError(f"{name} must be a finite 2x2 matrix (px/rad), got {J.tolist()!r}")
    if abs(np.linalg.det(J)) < 1e-9 * max(1.0, np.abs(J).max()) ** 2:
        raise ValueError(f"{name} must be invertible, got {J.tolist()!r}")
    return J


def coupling(J_true, J_est) -> dict:
    """The decoupled open loop's gain matrix ``J Ĵ^-1`` (12): per-axis ``delta`` and cross-coupling."""
    M = check_jacobian(J_true, "jacobian_true") @ np.linalg.inv(check_jacobian(J_est, "jacobian_estimate"))
    return {"matrix": M.tolist(), "delta": (np.diag(M) - 1.0).tolist(),
            "cross_coupling": [float(M[0, 1]), float(M[1, 0])],
            "eigenvalues": sorted(np.linalg.eigvals(M).real.tolist())}


class JointDrives:
    """Two velocity-controlled joints: saturation then first-order lag, integrated exactly.

    Parameters
    ----------
    tau : float
        Time constant of each drive's velocity loop, s (> 0).
    v_max : float
        Saturation of the joint velocity reference, rad/s (> 0).
    """

    def __init__(self, tau: float, v_max: float):
        self.tau = check_positive(tau, "actuator_time_constant")
        self.v_max = check_positive(v_max, "joint_velocity_limit")
        self.q = np.zeros(2)  # joint positions, rad
        self.v = np.zeros(2)  # joint velocities, rad/s

    def advance(self, v_ref, h: float) -> np.ndarray:
        """Hold ``v_ref`` (rad/s) for ``h`` s; return the joint positions (rad) at the end.

        Exact solution of ``tau dv/dt = sat(v_ref) - v``, ``dq/dt = v`` for a constant input.
        """
        w = np.clip(v_ref, -self.v_max, self.v_max)
        decay = np.exp(-h / self.tau)
        self.q = self.q + w * h + (self.v - w) * self.tau * (1.0 - decay)
        self.v = w + (self.v - w) * decay
        return self.q
