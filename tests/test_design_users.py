"""The users of the design and of the shared helpers run the code they replace, bit for bit (issue 11).

* :func:`repswitch.studies.breathing.build_controller` builds the paper's schemes from a
  :class:`~repswitch.design.ControllerDesign` (its default threshold, the former ``default_sigma``);
* :func:`repswitch.predictive.closedloop.predictive_polytope` is :func:`~repswitch.robustness.polytope.affine_modes`
  of the frozen loops;
* the falsification's growth is :func:`repswitch.closedloop.spectral_radius` of the cycle;
* :class:`~repswitch.predictive.controller.PredictiveController` and :class:`~repswitch.predictive.controller.PredictiveBatch`
  step through one function, with the switch held or free, before and after the activation;
* the stored measurement of notebook 08 loads from ``data/`` (or ``REPSWITCH_DATA``, or a given
  folder), checked against the ``MANIFEST``.
"""
import json
import shutil

import numpy as np
import pytest

from repswitch.studies.breathing import build_controller
from repswitch.closedloop import spectral_radius
from repswitch.design import ControllerDesign
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.loop import close_loop, close_loop_batch
from repswitch.plants import endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.predictive.predictors import make_predictor
from repswitch.predictive.controller import PredictiveBatch, PredictiveController
from repswitch.predictive.closedloop import frozen_modes, predictive_loop, predictive_polytope
from repswitch.robustness.bounds.falsify import dwell_worst_sequence, worst_sequence
from repswitch.robustness.polytope import AffineModes
from repswitch.switching import FixedMode, SwitchingLaw, default_sigma
from repswitch.io.paths import data_dir
from repswitch.io.traces import MEASUREMENT_KEYS, load_measurement

MODEL = endoscope_axis()


# ------------------------------------------------------------------ build_controller
def test_the_paper_schemes_of_the_study_run_the_design_and_its_default_threshold():
    switched = build_controller("prc+c+switch", 125, C=2.0, Cref=3.0)
    assert switched.switching == SwitchingLaw(default_sigma(RepetitiveController(MODEL, 125)))   # the former law
    assert switched.switching == ControllerDesign(MODEL, 125).law
    assert (switched.design.N, switched.design.C, switched.design.Cref) == (125, 2.0, 3.0)
    plain = build_controller("prc+c", 125)
    assert plain.scheme == "feedback" and plain.switching is None and plain.design.C == 4.0


@pytest.mark.parametrize("scheme, law", [("c-alone", False), ("predictive-rls", True),
                                         ("predictive-rls-noswitch", False), ("predictive-kalman", True),
                                         ("predictive-rls+memory", True)])
def test_the_predictive_schemes_of_the_study_keep_their_predictor_and_law(scheme, law):
    c = build_controller(scheme, 125, noise_std=0.7)
    assert c.switching == (EventSwitch(noise_std=0.7) if law else None)
    assert c.predictor.horizon == MODEL.d


def test_bad_arguments_of_build_controller_are_named():
    with pytest.raises(ValueError, match="scheme must be one of"):
        build_controller("pid", 125)
    with pytest.raises(ValueError, match="noise_std must be >= 0"):
        build_controller("c-alone", 125, noise_std=-1.0)                # checked even where it is not used


# ------------------------------------------------------------------ predictive_polytope
def test_predictive_polytope_is_the_affine_fit_of_the_frozen_loops():
    pred = make_predictor("rls+memory", MODEL.d, N=25, loop=(MODEL, 4.0))
    modes = predictive_polytope(MODEL, pred, 4.0)
    for f, a0, a_half in zip(frozen_modes(pred), modes.A0, modes.at(0.3)):
        assert np.array_equal(a0, np.asarray(predictive_loop(MODEL, f, 4.0, 0.0).A))
        np.testing.assert_allclose(a_half, np.asarray(predictive_loop(MODEL, f, 4.0, 0.3).A), rtol=0, atol=1e-12)


# ------------------------------------------------------------------ falsification
def test_falsification_growth_is_the_spectral_radius_of_the_cycle():
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])
    modes = AffineModes.certain(0.5 * np.eye(2), 1.2 * rot)
    frozen = dwell_worst_sequence(modes, 0.0, dwell=2)
    assert frozen.sequence == (1,) and frozen.growth == spectral_radius(1.2 * rot)
    one = worst_sequence(modes, 0.0, max_length=1, max_dwell=1)
    assert one.sequence == (1,) and one.growth == spectral_radius(1.2 * rot @ np.eye(2))


# ------------------------------------------------------------------ one step for one run and a batch
def test_one_run_and_a_batch_share_one_step():
    assert PredictiveBatch.step is PredictiveController.step


@pytest.mark.parametrize("switching", [None, FixedMode(1), FixedMode(2), EventSwitch()])
def test_a_batch_row_is_its_own_run_whatever_the_switch(switching):
    n, k_on = 400, 60
    t = np.arange(n) * MODEL.Ts
    D = np.array([30 * np.sin(2 * np.pi * t / 2.0), 20 * np.sin(2 * np.pi * t / 2.0 + 1.0) + (t > 8) * 15.0])
    noise = np.random.default_rng(3).normal(0.0, 0.5, D.shape)

    def predictor():
        return make_predictor("rls", MODEL.d, loop=(MODEL, 4.0))

    batch = PredictiveBatch(MODEL, predictor(), switching=switching, size=2)
    rows = close_loop_batch(batch, MODEL, np.zeros(n), D, noise=noise, delta=[0.0, 0.2], pixel_size=1.0, k_on=k_on)
    for b in range(2):
        one = close_loop(PredictiveController(MODEL, predictor(), switching=switching), MODEL, np.zeros(n), D[b],
                         noise=noise[b], delta=[0.0, 0.2][b], pixel_size=1.0, k_on=k_on)
        for name in ("y", "u", "p_inc", "switch"):
            assert np.array_equal(np.asarray(rows[b][name], dtype=float), np.asarray(one[name], dtype=float)), name
    if switching == FixedMode(2):
        assert not np.asarray(rows[0]["switch"])[:k_on].any() and np.asarray(rows[0]["switch"])[k_on:].all()


# ------------------------------------------------------------------ stored measurements
def test_the_stored_first_order_measurement_is_the_one_of_notebook_08():
    m = load_measurement("first_order_n125")
    assert set(MEASUREMENT_KEYS) <= set(m)
    n125 = m["values"]["first_order_n125"]
    assert n125["verdict"] == "inconclusive" and n125["checked_margin"] == -0.031573
    assert [row["N"] for row in m["values"]["first_order_cost_vs_N"]] == [15, 25, 50, 75, 100, 125]
    assert m["measured"]["commit"].startswith("906b9dc") and "lmi.py" in m["regenerate"]["first_order_cost_vs_N"]


def _copy_data(tmp_path):
    for p in data_dir().iterdir():
        shutil.copy(p, tmp_path / p.name)
    return tmp_path


def test_a_measurement_is_found_through_repswitch_data_or_a_given_folder(tmp_path, monkeypatch):
    d = _copy_data(tmp_path)
    expected = load_measurement("first_order_n125")
    assert load_measurement("first_order_n125", d) == expected
    monkeypatch.setenv("REPSWITCH_DATA", str(d))
    assert load_measurement("first_order_n125") == expected


def test_a_changed_measurement_is_refused(tmp_path):
    d = _copy_data(tmp_path)
    path = d / "first_order_n125.json"
    path.write_text(path.read_text().replace("-0.031573", "-0.031574", 1))
    with pytest.raises(ValueError, match=r"first_order_n125.json: the file differs from .*MANIFEST"):
        load_measurement("first_order_n125", d)


@pytest.mark.parametrize("name, match", [("../first_order_n125", "name must be a file name"),
                                         ("first_order_n125.json", "without '.json'"), ("", "name must be"),
                                         ("absent", "measurement not found")])
def test_bad_measurement_names_are_named(name, match):
    with pytest.raises(ValueError, match=match):
        load_measurement(name)


def test_a_users_measurement_without_its_keys_is_refused(tmp_path):
    (tmp_path / "mine.json").write_text(json.dumps({"values": {}}))         # no MANIFEST: a user's own file
    with pytest.raises(ValueError, match=r"missing key\(s\) \['description', 'measured', 'regenerate'\]"):
        load_measurement("mine", tmp_path)
    (tmp_path / "mine.json").write_text("{")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_measurement("mine", tmp_path)


def test_replay_predictive_runs_the_design_it_is_given():
    # the loose arguments build a PredictiveDesign; giving that design runs the same loop, bit for bit
    from repswitch.predictive.design import PredictiveDesign
    from repswitch.replay import replay_predictive

    Ts, period = 0.04, 4.0
    t = np.arange(0.0, 30.0, Ts)
    d = 20.0 * np.sin(2 * np.pi * t / period) + 3.0 * np.sin(4 * np.pi * t / period + 0.4)
    loose = replay_predictive(d, Ts, period, predictor="rls+memory", C=3.0, noise_std=0.7)
    model = endoscope_axis(Ts)
    design = PredictiveDesign(model, make_predictor("rls+memory", model.d, N=100, loop=(model, 3.0)), 3.0, 4.0,
                              EventSwitch(noise_std=0.7))
    given = replay_predictive(d, Ts, design)
    for name in ("y", "u", "switch"):
        assert np.array_equal(getattr(loose, name), getattr(given, name)), name
    assert np.std(loose.y[-int(2 * period / Ts):]) < 0.2 * np.std(d)   # and it compensates the motion
    with pytest.raises(ValueError, match="C, noise_std must not be given with a PredictiveDesign"):
        replay_predictive(d, Ts, design, C=3.0, noise_std=0.7)
    with pytest.raises(ValueError, match="mismatched sampling periods"):
        replay_predictive(d, 0.02, design)
