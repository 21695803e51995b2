"""Faults of issue 10: no false certificate, no silently wrong block simulation, no tampered data.

The seeded loops over random draws here (each failure message names the draw) sweep fixed
grids; ``tests/test_properties.py`` searches the same properties with ``hypothesis``.
"""
import json
import shutil
import warnings

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.cli import main
from repswitch.filters import paper_q, unit_q
from repswitch.plants import DiscretePlant, endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.robustness import FirstOrderTest, LMITest
from repswitch.robustness.certificate import (CERTIFIED, DEFAULT_MARGIN, MIN_MARGIN, NOT_CERTIFIED, SPECTRAL_TOL,
                                              check_margin)
from repswitch.robustness.polytope import AffineModes, loop_polytope
from repswitch.robustness.maps.region import make_test, search_limits
from repswitch.scenarios import get_scenario
from repswitch.schemes import CSV_COLUMNS, simulate, simulate_signals
from repswitch.switching import FixedMode, SwitchingLaw, default_sigma, detector_window
from repswitch.io.paths import data_dir
from repswitch.io.traces import check_manifest, load_trace

DATA = data_dir()
SCHEMES = ("prc", "feedforward", "feedback", "switching")


def rotation(theta):
    return np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])


def random_orthogonal(rng, n):
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.diag(r))


# ------------------------------------------------------------------ 1. no false certificate

@pytest.mark.parametrize("margin", [1e-300, 1e-20, 1e-10, 0.999e-9, 0.0, -1e-6, 1.0, 2.0, float("nan"), True, "1e-6"])
@pytest.mark.parametrize("backend", ["kyp", "first-order", "cvxpy"])
def test_a_margin_below_the_rounding_floor_is_rejected(margin, backend):
    with pytest.raises(ValueError, match=r"margin must be a number in \[1e-09, 1\)"):
        make_test(AffineModes.certain(0.5 * np.eye(2), 0.5 * np.eye(2)), "quadratic", backend, margin=margin)


def test_the_default_margin_and_the_floor_are_accepted():
    assert MIN_MARGIN == 1e-9 and DEFAULT_MARGIN == 1e-6
    assert check_margin(DEFAULT_MARGIN) == 1e-6 and check_margin(MIN_MARGIN) == 1e-9
    assert check_margin(0.5) == 0.5


def test_cli_certify_rejects_a_margin_below_the_floor(tmp_path, capsys):
    out = tmp_path / "c.json"
    with pytest.raises(SystemExit) as exc:
        main(["certify", "--N", "15", "--margin", "1e-20", "--json", str(out)])
    assert exc.value.code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]   # after the progress lines
    assert last.startswith("repswitch certify: error: margin must be a number in [1e-09, 1)") and "1e-20" in last
    assert not out.exists()


@pytest.mark.filterwarnings("ignore::scipy.linalg.LinAlgWarning")
@pytest.mark.parametrize("kind, backend", [("quadratic", "first-order"), ("switched", "first-order"),
                                           ("quadratic", "cvxpy"), ("switched", "cvxpy")])
def test_a_rotation_pair_is_never_certified(kind, backend):
    rng = np.random.default_rng(10)
    for draw in range(6):
        theta = rng.uniform(0.05, np.pi)
        margin = float(10 ** rng.uniform(-9, -3))
        R = rotation(theta)
        r = make_test(AffineModes.certain(R, R), kind, backend, margin=margin)(0.0, 0.0)
        assert r.verdict == NOT_CERTIFIED and r.solver_status == "unstable_vertex", (draw, theta, margin, r.message)
        assert "marginally stable" in r.message


@pytest.mark.filterwarnings("ignore::scipy.linalg.LinAlgWarning")
@pytest.mark.parametrize("kind, backend", [("quadratic", "first-order"), ("switched", "first-order"),
                                           ("quadratic", "cvxpy")])
def test_marginal_and_stable_matrices_at_the_threshold(kind, backend):
    """Random pairs scaled to a spectral radius 1 - gap: never certified within SPECTRAL_TOL of 1, else certified."""
    rng = np.random.default_rng(3)
    for draw in range(4):
        n = int(rng.integers(2, 4))
        mats = [random_orthogonal(rng, n) for _ in range(2)]  # common Lyapunov function P = I
        for gap in (0.0, 0.3 * SPECTRAL_TOL, -1e-12):         # marginal, marginal to eigvals, unstable
            modes = AffineModes.certain(*[(1 - gap) * Q for Q in mats])
            r = make_test(modes, kind, backend)(0.0, 0.0)
            assert r.verdict == NOT_CERTIFIED, (draw, gap, r.message)
        modes = AffineModes.certain(*[(1 - 1e-3) * Q for Q in mats])   # stable: 1 - rho^2 ~ 2e-3 >> 1e-6
        r = make_test(modes, kind, backend)(0.0, 0.0)
        assert r.verdict == CERTIFIED and r.checked_margin >= DEFAULT_MARGIN, (draw, r.message)


def test_the_loop_at_its_spectral_limit_is_never_certified_by_any_backend():
    modes = loop_polytope(ControllerDesign.paper(15, 4.0))
    lo, hi = search_limits(modes)                      # a mode has spectral radius 1 at each end
    assert max(np.max(np.abs(np.linalg.eigvals(A))) for A in modes.at(hi)) == pytest.approx(1.0, abs=1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for kind, backend in (("quadratic", "kyp"), ("quadratic", "first-order"), ("switched", "first-order")):
            test = make_test(modes, kind, backend)
            assert test(0.0, hi).verdict == NOT_CERTIFIED, (kind, backend)
            assert test(lo, 0.0).verdict == NOT_CERTIFIED, (kind, backend)
            assert test(-0.2, 0.2).verdict == CERTIFIED, (kind, backend)  # genuinely stable: still certified


def test_lmi_and_first_order_agree_on_a_stable_pair():
    A1, A2 = np.array([[0.6, 0.3], [-0.2, 0.5]]), np.array([[0.4, -0.3], [0.1, 0.7]])
    modes = AffineModes((A1, A2), (0.1 * np.eye(2), 0.1 * np.eye(2)))
    for test in (LMITest(modes), FirstOrderTest(modes)):
        r = test(-0.2, 0.2)
        assert r.verdict == CERTIFIED and r.checked_margin >= DEFAULT_MARGIN


# ------------------------------------------------------------------ 2. block simulator = per-sample reference

def test_detector_window_states_its_smallest_n():
    assert detector_window(7, 4)[0] == 0 and detector_window(8, 4)[0] == 0 and detector_window(9, 4)[0] == 1
    with pytest.raises(ValueError, match=r"N must be >= 2 d - 1 = 7 .* got N = 6 with d = 4"):
        detector_window(6, 4)
    with pytest.raises(ValueError, match=r"N must be >= 2 d - 1 = 7"):
        simulate_signals("prc", ControllerDesign(endoscope_axis(), 6, unit_q()), np.zeros(50), np.zeros(50))


def _signals(rng, N, n):
    k = np.arange(n)
    r = rng.uniform(0, 20) * np.sin(2 * np.pi * k / N + rng.uniform(0, 6))
    d = rng.uniform(5, 40) * np.sin(2 * np.pi * k / N) + rng.uniform(-30, 30) * (k >= rng.integers(2 * N, n))
    return r, d + rng.normal(0, rng.uniform(0, 1), n)


def test_block_simulator_equals_the_per_sample_reference_for_every_admissible_n():
    import control

    rng = np.random.default_rng(2024)
    smallest = paper_q().m + endoscope_axis().d                    # 7 = m + d = 2 d - 1
    for N in range(smallest, 31):
        prc = RepetitiveController(endoscope_axis(), N, paper_q())
        for scheme in SCHEMES:
            deltas = rng.uniform(-0.5, 0.5, size=2)
            c = rng.uniform(1.0, 6.0)
            C = c if rng.random() < 0.6 else control.tf([c, -0.8 * c], [1.0, -0.5], prc.Ts)
            pick = rng.integers(4)
            law = (SwitchingLaw(default_sigma(prc) * rng.uniform(0.3, 3.0), ("period", "level")[pick % 2])
                   if pick < 2 else FixedMode(int(pick - 1)))
            plant = None if rng.random() < 0.7 else DiscretePlant(b=[prc.Ts], a=[1.0, -1.0], d=5, Ts=prc.Ts)
            r, d = _signals(rng, N, 12 * N)
            kw = dict(k_on=int(rng.integers(0, 3 * N)), delta=deltas, plant=plant)
            design = ControllerDesign(prc.model, N, prc.q, C=C, Cref=C, switching=law)
            a = simulate_signals(scheme, design, r, d, method="block", **kw)
            b = simulate_signals(scheme, design, r, d, method="sample", **kw)
            where = f"N = {N}, scheme {scheme}, delta {deltas}, C {C}, law {law}, plant {plant}"
            assert np.array_equal(a.switch, b.switch), where
            for col in CSV_COLUMNS:
                worst = np.max(np.abs(np.asarray(getattr(a, col)) - np.asarray(getattr(b, col))))
                assert worst < 1e-9, f"{col}: {worst:.3g} at {where}"


@pytest.mark.parametrize("N, scheme", [(7, "prc"), (7, "switching"), (8, "switching"), (9, "feedback")])
def test_cli_simulate_at_the_smallest_n_equals_the_reference(tmp_path, capsys, N, scheme):
    out = tmp_path / "s.csv"
    assert main(["simulate", "--N", str(N), "--scheme", scheme, "--delta", "0.2", "--out", str(out)]) == 0
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    header = out.read_text().splitlines()[0].split(",")
    sc = get_scenario("fig5")
    prc = RepetitiveController(endoscope_axis(sc.Ts), N, paper_q())
    design = ControllerDesign(prc.model, prc.N, prc.q, switching=SwitchingLaw(default_sigma(prc)))
    ref = simulate(scheme, sc, design, delta=0.2, method="sample")
    assert np.max(np.abs(rows[:, header.index("y")] - ref.y)) < 1e-2   # the CSV has 3 decimals
    assert json.loads(capsys.readouterr().out)["peak_error_px"] == pytest.approx(np.max(np.abs(ref.error)), abs=1e-9)


# ------------------------------------------------------------------ 3. tampered data refused

def _copy_data(tmp_path):
    for p in DATA.iterdir():
        shutil.copy(p, tmp_path / p.name)
        (tmp_path / p.name).chmod(0o644)
    return tmp_path


def _change_one_digit(path):
    lines = path.read_text().splitlines(keepends=True)
    cells = lines[100].split(",")
    last = cells[1].rstrip()[-1]
    cells[1] = cells[1][:-1] + ("1" if last != "1" else "2")
    lines[100] = ",".join(cells)
    path.write_text("".join(lines))


def test_one_changed_digit_is_refused_by_load_trace(tmp_path):
    d = _copy_data(tmp_path)
    assert load_trace(d / "open_loop_device.csv").t.size == 1501     # the intact copy loads
    expected = [ln.split()[0] for ln in (d / "MANIFEST").read_text().splitlines()
                if ln.endswith("  open_loop_device.csv")][0]
    _change_one_digit(d / "open_loop_device.csv")
    with pytest.raises(ValueError, match=rf"open_loop_device.csv: the file differs from .*MANIFEST: "
                                         rf"sha256 expected {expected}, actual [0-9a-f]{{64}}"):
        load_trace(d / "open_loop_device.csv")
    assert check_manifest(d) == ["open_loop_device.csv"]


def test_a_changed_sidecar_is_refused(tmp_path):
    d = _copy_data(tmp_path)
    side = d / "fig13a_prc.json"
    side.write_text(side.read_text().replace('"period_s": 5.0', '"period_s": 4.0'))
    with pytest.raises(ValueError, match=r"fig13a_prc.json: the file differs from .*MANIFEST"):
        load_trace(d / "fig13a_prc.csv")


def test_cli_replay_refuses_a_tampered_trace(tmp_path, capsys):
    (tmp_path / "data").mkdir()
    d = _copy_data(tmp_path / "data")
    _change_one_digit(d / "open_loop_human.csv")
    out = tmp_path / "out.csv"
    with pytest.raises(SystemExit) as exc:
        main(["replay", "--trace", str(d / "open_loop_human.csv"), "--out", str(out)])
    assert exc.value.code == 2
    assert "open_loop_human.csv: the file differs from" in capsys.readouterr().err
    assert not out.exists()


def test_a_file_without_manifest_loads_unchecked(tmp_path):
    for suffix in (".csv", ".json"):
        shutil.copy(DATA / f"open_loop_device{suffix}", tmp_path / f"open_loop_device{suffix}")
    _change_one_digit(tmp_path / "open_loop_device.csv")      # a user's own edited file
    assert load_trace(tmp_path / "open_loop_device.csv").t.size == 1501


@pytest.mark.parametrize("text, match", [
    ("", "the MANIFEST is empty"),
    ("\n", "line 1 is blank"),
    ("LINE0\n\n", "line 2 is blank"),
    ("LINE0\n   \n", "line 2 is blank"),
    ("LINE0\nnot-a-digest  open_loop_device.csv\n", "line 2 is malformed"),
    ("LINE0\n" + "0" * 63 + "  open_loop_device.csv\n", "line 2 is malformed"),
    ("LINE0\n" + "g" * 64 + "  open_loop_device.csv\n", "line 2 is malformed"),
    ("LINE0\n" + "0" * 64 + "\n", "line 2 is malformed"),
    ("LINE0\nLINE0\n", "line 2 lists 'open_loop_device.csv' a second time"),
])
def test_a_broken_manifest_is_an_error(tmp_path, text, match):
    d = _copy_data(tmp_path)
    line0 = [ln for ln in (DATA / "MANIFEST").read_text().splitlines() if ln.endswith("  open_loop_device.csv")][0]
    (d / "MANIFEST").write_text(text.replace("LINE0", line0))
    with pytest.raises(ValueError, match=match):
        check_manifest(d)
    with pytest.raises(ValueError, match=match):
        load_trace(d / "open_loop_device.csv")


def test_data_files_the_manifest_does_not_list_are_reported(tmp_path):
    d = _copy_data(tmp_path)
    shutil.copy(d / "open_loop_device.csv", d / "extra.csv")
    (d / "extra.json").write_text("{}")
    (d / "notes.txt").write_text("not a data file")
    assert check_manifest(d) == ["extra.csv", "extra.json"]
    lines = (d / "MANIFEST").read_text().splitlines()
    (d / "MANIFEST").write_text("\n".join(ln for ln in lines if "fig13b" not in ln) + "\n")
    assert check_manifest(d) == ["extra.csv", "extra.json", "fig13b_feedback.csv", "fig13b_feedback.json"]
    (d / "open_loop_human.json").unlink()
    assert check_manifest(d)[0] == "open_loop_human.json"  # listed but missing


# ------------------------------------------------------------------ 4. sizes checked up front
def test_detector_noise_level_is_the_direct_convolution_and_scales_to_long_periods():
    from repswitch.switching import detector_noise_level

    for N in (7, 15, 125):
        prc = RepetitiveController(endoscope_axis(), N, paper_q())
        lags = detector_window(N, prc.model.d)
        w = np.zeros(lags[-1] + 1)
        w[lags] = 1.0
        s = np.zeros(N + prc.q.m + 1)
        s[0] = 1.0
        s[N - prc.q.m:] -= prc.q.causal_taps
        assert detector_noise_level(prc) == pytest.approx(np.linalg.norm(np.convolve(w, s)), rel=1e-13)
    big = RepetitiveController(endoscope_axis(), 2_000_000, paper_q())   # O(N^2) before: hours
    assert np.isfinite(detector_noise_level(big))


def test_a_period_longer_than_the_run_is_refused():
    prc = RepetitiveController(endoscope_axis(), 200, paper_q())
    with pytest.raises(ValueError, match=r"N = 200 must be smaller than the run's 200 samples"):
        simulate_signals("feedback", ControllerDesign(prc.model, prc.N, prc.q), np.zeros(200), np.ones(200), k_on=0)


def test_cli_simulate_refuses_n_beyond_the_run_before_allocating(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--N", "10000000", "--out", str(tmp_path / "o.csv")])
    err = capsys.readouterr().err
    assert info.value.code == 2 and "--N must be smaller than the run's 2501 samples" in err
    assert not (tmp_path / "o.csv").exists()


@pytest.mark.parametrize("backend", ["kyp", "first-order", "cvxpy"])
def test_c_zero_leaves_the_integrator_and_is_not_certified_by_any_backend(backend):
    modes = loop_polytope(ControllerDesign.paper(15, 0.0))
    result = make_test(modes, "quadratic", backend)(-0.325, 0.3)
    assert result.verdict == NOT_CERTIFIED and not result.certified
    assert "spectral radius 1" in result.message


def test_kyp_with_an_unstable_nominal_loop_certifies_nothing():
    """An interval away from delta = 0 whose ends are stable, around a nominal loop that is not:
    the multiplier test (built around delta = 0) must not answer."""
    modes = loop_polytope(ControllerDesign.paper(15, 4.0))
    result = make_test(modes, "quadratic", "kyp")
    result.nominal_radius = 1.0                     # as if mode 1 at delta = 0 were marginal
    out = result(-0.1, 0.1)
    assert out.verdict != CERTIFIED and "built around mode 1 at delta = 0" in out.message


# ------------------------------------------------------------------ 5. the "also" list of issue 10
def test_save_trace_refuses_columns_of_different_lengths(tmp_path):
    from repswitch.io.traces import save_trace

    cols = {"t": np.arange(5) * 0.04, "y_x": np.zeros(4)}
    with pytest.raises(ValueError, match=r"same length .*'t': 5, 'y_x': 4"):
        save_trace(tmp_path / "a.csv", cols, {"t": "s", "y_x": "px"}, {})
    assert not (tmp_path / "a.csv").exists()


def test_a_q_of_peak_gain_above_one_warns_with_the_delta_it_still_covers():
    from repswitch.filters import ZeroPhaseFIR

    with pytest.warns(UserWarning, match=r"peak gain 5 > 1: .*\|delta\| < 0.2,"):
        RepetitiveController(endoscope_axis(), 15, ZeroPhaseFIR([5.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        RepetitiveController(endoscope_axis(), 15, paper_q())      # peak gain 1 (at DC): silent
        RepetitiveController(endoscope_axis(), 15, unit_q())


@pytest.mark.parametrize("a, order, stable", [([1.0, -1.0], 1, True), ([1.0, -2.0, 1.0], 2, True),
                                              ([1.0, -1.5, 0.5], 1, True), ([1.0, -(1 + 1e-5)], 0, False),
                                              ([1.0, -(1 - 1e-5)], 0, True), ([1.0, -0.9], 0, True)])
def test_integrators_are_exact_factors_not_poles_near_one(a, order, stable):
    plant = DiscretePlant(b=[0.04], a=a, d=4, Ts=0.04)
    assert plant.integrator_order() == order and plant.is_stable_or_integral() == stable


def test_a_pole_just_outside_one_is_named_by_the_prc():
    plant = DiscretePlant(b=[0.04], a=[1.0, -(1 + 1e-5)], d=4, Ts=0.04)
    with pytest.raises(ValueError, match=r"pole\(s\) 1.00001 on or outside the unit circle"):
        RepetitiveController(plant, 15)
