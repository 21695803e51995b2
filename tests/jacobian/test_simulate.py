"""The two-axis scheme run sample by sample (:mod:`repswitch.jacobian.simulate`): the state space of
:mod:`repswitch.jacobian.loop` in the modes its switch takes, two SISO runs when ``M = I``, and the
emulated test bed with its imperfections off."""
import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.jacobian.loop import law_modes, two_axis_loop
from repswitch.jacobian.simulate import simulate_two_axis
from repswitch.jacobian.uncertainty import rotation
from repswitch.plants import endoscope_axis
from repswitch.schemes import simulate_signals
from repswitch.switching import SwitchingLaw
from repswitch.testbed import Camera, DeviceMotion, Experiment, Push, TestBed, run_experiment

N = 15


def _signals(n=900, seed=5):
    """Periodic disturbances of period N on both axes, two steps and a reference step on x."""
    k = np.arange(n)
    rng = np.random.default_rng(seed)
    d = np.column_stack([20 * np.sin(2 * np.pi * k / N) + 6 * np.cos(4 * np.pi * k / N),
                         -15 * np.sin(2 * np.pi * k / N + 0.7)]) + 0.2 * rng.normal(size=(n, 2))
    d[300:, 0] += 12.0
    d[520:, 1] -= 9.0
    r = np.zeros((n, 2))
    r[700:, 0] = 5.0
    return r, d


def _state_space_run(design, M, modes_per_sample, r, d):
    """``x+ = A_s x + B_s w``, ``y = C_s x + D_s w`` with the loop of the modes of each sample."""
    loops = {m: two_axis_loop(design, M, m) for m in law_modes("per-axis")}
    mats = {m: [np.asarray(getattr(sys, a)) for a in "ABCD"] for m, sys in loops.items()}
    x = np.zeros(loops[(1, 1)].nstates)
    y = np.empty((r.shape[0], 4))
    for k, m in enumerate(modes_per_sample):
        A, B, C, D = mats[m]
        w = np.concatenate([r[k], d[k]])
        y[k] = C @ x + D @ w
        x = A @ x + B @ w
    return y


@pytest.mark.parametrize("law", ["common", "per-axis"])
def test_simulation_is_the_state_space_sample_for_sample_under_switching(law):
    design = ControllerDesign.paper(N, 4.0, switching=SwitchingLaw(15.0))
    M = rotation(np.radians(15.0), 1.1)
    r, d = _signals()
    run = simulate_two_axis(design, M, r, d, law=law)
    closed = run["switch"].astype(bool)
    if law == "common":
        assert np.array_equal(closed[:, 0], closed[:, 1])
    assert closed.any() and not closed.all()
    if law == "per-axis":
        assert np.any(closed[:, 0] != closed[:, 1])   # the axes switch apart
    modes = [(1 + int(cx), 1 + int(cy)) for cx, cy in closed]
    # Figs. 9-10 have R where the scheme has its ideal response Yth
    y = _state_space_run(design, M, modes, run["yth"], d)
    scale = np.abs(run["y"]).max()
    assert scale > 20
    np.testing.assert_allclose(y[:, :2], run["y"], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(y[:, 2:], run["yth"] - run["y"], rtol=0, atol=1e-9 * scale)


def test_decoupled_axes_are_two_siso_runs():
    design = ControllerDesign.paper(N, 4.0, switching=SwitchingLaw(15.0))
    r, d = _signals()
    run = simulate_two_axis(design, np.eye(2), r, d, law="per-axis", k_on=40)
    for a in (0, 1):
        ref = simulate_signals("switching", design, r[:, a], d[:, a], k_on=40, method="sample")
        for name in ("y", "u", "ur", "url", "switch", "detector"):
            np.testing.assert_allclose(run[name][:, a], getattr(ref, name), rtol=0, atol=1e-12)


def test_emulated_test_bed_without_imperfections_is_the_two_axis_loop(ideal_camera_bed):
    bed, design = ideal_camera_bed
    exp = Experiment("coupled", "switching", duration=40.0, t_on=5.0, reference_steps=((12.0, (20.0, -30.0)),),
                     breathing=DeviceMotion(), pushes=(Push(21.0, (5.0, 40.0)),), N=125)
    rec = run_experiment(bed, exp, design)
    cols = rec.columns
    M = np.asarray(bed.jacobian_true) @ np.linalg.inv(np.asarray(bed.jacobian_estimate))
    r = np.column_stack([cols["r_x"], cols["r_y"]])
    d = np.column_stack([cols["d_x"], cols["d_y"]])
    run = simulate_two_axis(design, M, r, d, law="per-axis", k_on=int(round(5.0 / bed.Ts)))
    assert np.any(M - np.diag(np.diag(M)))                        # the axes are coupled
    assert run["switch"].any()
    for name in ("y", "u", "switch"):
        sim = run[name]
        emu = np.column_stack([cols[f"{name}_x"], cols[f"{name}_y"]])
        np.testing.assert_allclose(emu, sim, rtol=0, atol=1e-6 * max(1.0, np.abs(sim).max()))


@pytest.fixture
def ideal_camera_bed():
    """The default test bed's Jacobians with instantaneous, unsaturated drives and an ideal camera."""
    bed = TestBed(actuator_time_constant=1e-12, joint_velocity_limit=1e12,
                  camera=Camera(latency=3, pixel_size=0.0, noise_std=0.0, drop_rate=0.0))
    return bed, ControllerDesign(endoscope_axis(bed.Ts), 125, switching=SwitchingLaw(60.0))


def test_bad_signals_are_named():
    design = ControllerDesign.paper(N, 4.0)
    r, d = _signals(60)
    with pytest.raises(ValueError, match=r"r must be a finite array of shape \(n, 2\)"):
        simulate_two_axis(design, np.eye(2), r[:, 0], d)
    with pytest.raises(ValueError, match="r and d must have the same shape"):
        simulate_two_axis(design, np.eye(2), r[:30], d)
    with pytest.raises(ValueError, match="law must be"):
        simulate_two_axis(design, np.eye(2), r, d, law="x")
    with pytest.raises(ValueError, match="k_on must be >= 0"):
        simulate_two_axis(design, np.eye(2), r, d, k_on=-1)
    with pytest.raises(ValueError, match="one switch rule for both axes"):
        simulate_two_axis((design, ControllerDesign.paper(N, 4.0, switching=SwitchingLaw(3.0))), np.eye(2), r, d)
