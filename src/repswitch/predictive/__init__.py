"""The predictive scheme (beyond the paper): the paper's architecture with a learnt predictor.

Feedforward ``Cref`` through the model, feedback ``C``, cancellation through ``P̂^-1`` and a
switching law, as in the paper; the period memory is replaced by a predictor of the disturbance
over the loop's own delay, learnt online.

* :mod:`.controller` — the controller per sample and in batches (entry point
  :class:`~repswitch.predictive.controller.PredictiveController`);
* :mod:`.predictors` — the predictors (period memory, RLS, RLS + memory, harmonic Kalman filter);
* :mod:`.eventswitch` — the switching law for real motion;
* :mod:`.closedloop` — the closed loop of both switch modes with the predictor frozen;
* :mod:`.design` — :class:`~repswitch.predictive.design.PredictiveDesign`, the controller the
  simulator runs and the modes the LMI tests analyse.
"""
