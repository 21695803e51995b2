"""The period memory plus a short-horizon correction learnt on its residual.

The memory predicts ``p_m = Q z^-(N-h) d̂``; its error now, ``rho[k] = d̂[k] - p_m[k-h]``, is what a
breath that is longer or shorter than the last leaves.  A second predictor (e.g. the RLS one)
predicts ``rho`` over the horizon, and since ``d̂[k+h] = p_m[k] + rho[k+h]`` the combined
prediction is ``p = p_m + rhô[k+h]``.  On increments: ``p̃ = p̃_m + F_r r`` with
``r = v - z^-h p̃_m = (1 - Q z^-N) v``.  With the corrector returning 0 it is the PRC's memory.
"""
from __future__ import annotations

import numpy as np

from .base import LinearPredictor, Predictor
from .memory import PeriodMemory

__all__ = ["MemoryWithCorrection"]


class MemoryWithCorrection(Predictor):
    """``p̃ = p̃_m + corrector(v - z^-h p̃_m)`` (see the module docstring).

    Parameters
    ----------
    memory : PeriodMemory
    corrector : Predictor
        Same horizon; learns on the memory's residual increments.
    """

    def __init__(self, memory: PeriodMemory, corrector: Predictor):
        if not isinstance(memory, PeriodMemory):
            raise ValueError(f"memory must be a PeriodMemory, got {type(memory).__name__}")
        if not isinstance(corrector, Predictor) or corrector.horizon != memory.horizon:
            raise ValueError("corrector must be a Predictor with the memory's horizon")
        super().__init__(memory.horizon)
        self.memory, self.corrector = memory, corrector
        self.reset()

    def reset(self):
        self.memory.reset()
        self.corrector.reset()
        self._pm = np.zeros(self.horizon)   # p̃_m[k-1], ..., p̃_m[k-h]
        self._k = 0

    def step(self, v, learn=True):
        self.corrector.adapt = self.adapt
        pm = self.memory.step(v, learn)
        r = v - self._pm[-1]
        self._pm[1:] = self._pm[:-1]
        self._pm[0] = pm
        return pm + self.corrector.step(r, learn)

    def frozen(self, event=False):
        """``[x_memory; x_corrector]``: the memory's state holds ``p̃_m[k-h]`` (its last entry), so
        ``r = v - p̃_m[k-h]`` is read from it; both modes in the same coordinates."""
        Am, Bm, Cm, Dm = self.memory.frozen(event).state_space()
        Ar, Br, Cr, Dr = self.corrector.frozen(event).state_space()
        nm, nr = Am.shape[0], Ar.shape[0]
        eh = np.zeros((1, nm))
        eh[0, -1] = 1.0                                           # p̃_m[k-h], see PeriodMemory.frozen
        A = np.zeros((nm + nr, nm + nr))
        A[:nm, :nm] = Am
        A[nm:, :nm] = -Br @ eh
        A[nm:, nm:] = Ar
        B = np.vstack([Bm, Br])
        C = np.hstack([Cm - Dr[0, 0] * eh, Cr])
        D = Dm + Dr
        return LinearPredictor(self.horizon, A, B, C, D, name="memory + correction" + (" (event)" if event else ""))

    def describe(self):
        return dict(super().describe(), memory=self.memory.describe(), corrector=self.corrector.describe())
