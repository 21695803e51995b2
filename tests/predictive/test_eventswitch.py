"""The event switch's batch (:meth:`EventSwitch.batch_runner`) is each run alone, row by row,
bit for bit (``np.array_equal``): through a push and its release (the law closes and re-arms)
and a long change cut at ``max_closed``."""
import numpy as np

from repswitch.predictive.eventswitch import EventSwitch


def test_event_switch_batch_is_each_run_alone(breathing_increments):
    v, learn = breathing_increments(n=2000, runs=3, seed=3)
    res = v * 3.0
    res[1, 900:930] += 40.0                           # a push and its release: the law closes and re-arms
    res[2, 1200:1400] += np.linspace(0, 60, 200)      # a long change: cut at max_closed
    noise = [0.5, 0.5, 1e-3]
    law = EventSwitch()
    alone = []
    for i in range(3):
        r = EventSwitch(noise_std=noise[i]).runner()
        alone.append(np.array([r.step(float(x)) for x in res[i]], dtype=float))
    batch = law.batch_runner(3, noise)
    out = [batch.step(res[:, k]) for k in range(res.shape[1])]
    for j in range(3):                                # S_w, sigma, closed
        assert np.array_equal(np.array([o[j] for o in out], dtype=float).T, np.array([a[:, j] for a in alone]))
    assert any(np.array([o[2] for o in out])[:, 1].tolist())
