"""The loop's rounding (:func:`repswitch.loop.close_loop` quantises with ``np.rint``) is
``np.round`` at 0 decimals, bit for bit (``tobytes``), without its per-call overhead."""
import numpy as np


def test_rint_is_round_at_zero_decimals():
    x = np.concatenate([np.random.default_rng(1).normal(0.0, 100.0, 100_000), np.arange(-50, 50) + 0.5,
                        [-0.0, 0.0, -0.3, 0.3, -0.5, 0.5, 1e300, -1e-300]])
    assert np.rint(x).tobytes() == np.round(x).tobytes()
    for v in x[-10:]:
        assert np.rint(np.float64(v)).tobytes() == np.round(np.float64(v)).tobytes()
