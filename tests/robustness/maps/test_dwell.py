"""Dwell rows and maps (repswitch.robustness.maps.dwell) and ``repswitch lmi-map --test dwell``.

References: the quadratic sides re-checked by ``eigvalsh`` on the vertex LMIs and refuted one step
beyond; the stored rows bracketed by destabilising signals rebuilt with ``matrix_power``; cached
tasks against the serial run.
"""
import json
import shutil

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.cli import main
from repswitch.io.output import dumps
from repswitch.robustness import loop_polytope
from repswitch.robustness.bounds.falsify import dwell_worst_sequence
from repswitch.robustness.bounds.spectral import mode_intervals
from repswitch.robustness.dwell.continuation import PathCover
from repswitch.robustness.maps import dwell as maps_dwell
from repswitch.robustness.maps.dwell import DwellSettings, dwell_gain_row, dwell_row, quadratic_sides
from repswitch.robustness.quadratic.kyp import MultiplierTest


@pytest.mark.slow
def test_quadratic_sides_are_certified_by_16_and_refuted_just_beyond(eig_margin):
    """Each side of quadratic_sides is a certificate of (16) on [delta_min, 0] / [0, delta_max] in the
    realisation named, re-checked here on the four vertex LMIs, and nothing certifies one bisection
    step beyond in either realisation; both sides contain the map's row (notebook 06: [-0.375, 0.35],
    delta at the input) and lie inside the per-mode spectral bounds."""
    tol = 0.004
    q = quadratic_sides(ControllerDesign.paper(15, 4.0), tol=tol)
    assert q["delta_min"] <= -0.375 and q["delta_max"] >= 0.35
    assert set(q["by"].values()) <= {"input", "output"}
    for key, interval, beyond in (("min", (q["delta_min"], 0.0), (q["delta_min"] - 2 * tol, 0.0)),
                                  ("max", (0.0, q["delta_max"]), (0.0, q["delta_max"] + 2 * tol))):
        test = MultiplierTest(loop_polytope(ControllerDesign.paper(15, 4.0), gain_at=q["by"][key]))
        r = test(*interval)
        assert r.certified
        P = r.P[0]
        assert eig_margin([P], [(0, A, 0) for A in test.modes.vertices(*interval)]) >= 1e-6
        for gain_at in ("input", "output"):
            assert not MultiplierTest(loop_polytope(ControllerDesign.paper(15, 4.0), gain_at=gain_at))(*beyond).certified
    spectral = mode_intervals(loop_polytope(ControllerDesign.paper(15, 4.0)))
    assert max(a for a, _ in spectral) < q["delta_min"] and q["delta_max"] < min(b for _, b in spectral)


#: N = 8, C = 4, the Geromel-Colaneri graph and coarse pieces: a small, fast row (those of the session
#: fixture dwell_row8, tests/robustness/conftest.py: the row of the default start, "pieces")
COARSE = dict(form="gc", h_min=0.05, tol=0.01)
COARSE_ARGS = ["lmi-map", "--test", "dwell", "--N", "8", "--gains", "4", "--dwell-form", "gc", "--h-min", "0.05",
               "--tol", "0.01"]

# the tests of the module fixtures below and of the session fixture dwell_row8 (tests/robustness/conftest.py, also
# read by maps/test_distributed.py) share one pytest-xdist worker (--dist loadgroup): each row once a run
ROWS8 = pytest.mark.xdist_group("dwell-rows-n8")
# the tests of the session fixture path_map8 (tests/robustness/conftest.py) share one with dwell/test_stored.py
PATH_MAP8 = pytest.mark.xdist_group("dwell-path-n8")


@pytest.fixture(scope="module")
def quadratic8():
    """:func:`dwell_gain_row` of ``COARSE`` with ``start="quadratic"``."""
    return dwell_gain_row(ControllerDesign.paper(8, 4.0), DwellSettings(start="quadratic", **COARSE))


def _as_json(row):
    """``row`` as the JSON of ``lmi-map`` holds it (tuples as lists, non-finite numbers as null)."""
    return json.loads(dumps(row))


@ROWS8
@pytest.mark.slow
def test_dwell_row_starts_its_pieces_at_the_quadratic_sides(quadratic8, sides8):
    """start="quadratic": the row records the quadratic sides and certifies at least them (the
    default "pieces" adds pieces of (16) first: test_dwell_row_runs_the_pieces_first_by_default); start="zero" starts at
    the nominal loop (here that of N = 7, the smallest loop); another start is refused."""
    row = quadratic8
    q = row["quadratic"]
    again = {k: v for k, v in sides8.items() if k != "certificates"}
    assert set(sides8["certificates"]) == {"min", "max"}        # matrices: seeds, not in the row
    assert row["start"] == "quadratic" and q == again | {"seconds": q["seconds"]}
    assert (row["certified_min"], row["certified_max"]) == (q["delta_min"], q["delta_max"])
    assert row["delta_min"] <= q["delta_min"] < 0 < q["delta_max"] <= row["delta_max"]
    zero = dwell_gain_row(ControllerDesign.paper(7, 4.0), DwellSettings(start="zero", **COARSE))
    assert zero["quadratic"] is None and (zero["certified_min"], zero["certified_max"]) == (0.0, 0.0)
    assert zero["start"] == "zero"
    with pytest.raises(ValueError, match="start must be one of"):
        DwellSettings(start="middle", **COARSE)


@ROWS8
@pytest.mark.slow
def test_dwell_row_runs_the_pieces_first_by_default(dwell_row8, quadratic8):
    """start="pieces" (the default): a phase "quadratic" before the graph phases, which start at its bound;
    start="quadratic" has none and certifies no more on the lower side."""
    row, plain = dwell_row8, quadratic8
    first = row["phases_min"][0]
    assert DwellSettings().start == "pieces"
    assert row["start"] == "pieces" and first["graph"] == "quadratic" and first["pieces"] > 0
    assert row["phases_min"][1]["graph"] == "gc" and row["delta_min"] <= first["bound"] < row["certified_min"]
    assert sum(first["by"].values()) == first["pieces"]
    assert [ph["graph"] for ph in plain["phases_min"]] == ["gc"]
    assert row["delta_min"] < plain["delta_min"] - 0.05


def _cached_runs(folder, interior):
    """The JSON of ``COARSE_ARGS`` (and ``interior``) with ``--cache folder/cache``, run twice: the second
    run reads the row back from the cache."""
    runs = []
    for name in ("tasks.json", "again.json"):
        assert main(COARSE_ARGS + interior + ["--cache", str(folder / "cache"), "--json", str(folder / name)]) == 0
        assert len(list((folder / "cache").glob("*.json"))) == 1
        runs.append(json.loads((folder / name).read_text()))
    return runs


@pytest.fixture(scope="module")
def tasks8(tmp_path_factory, dwell_tasks8):
    """:func:`_cached_runs` of ``COARSE_ARGS`` without ``--dwell-interior`` on a copy of the cache of the session
    fixture ``dwell_tasks8``: the command's task is the one computed there, read back from it (the command
    computing a task: test_lmi_map_dwell_as_cached_tasks_gives_the_serial_rows with ``--dwell-interior``)."""
    run, cache = dwell_tasks8
    folder = tmp_path_factory.mktemp("tasks8")
    shutil.copytree(cache, folder / "cache")
    runs = _cached_runs(folder, [])
    assert runs[0]["gains"] == _as_json(run.rows[8])       # the cached row, times included
    return runs


@ROWS8
@pytest.mark.slow
def test_lmi_map_dwell_json(tasks8, dwell_row8, without_times):
    """The JSON of the command (that of the cached task of ``tasks8``; the serial command writes the same
    fields, test_lmi_map_dwell_as_cached_tasks_gives_the_serial_rows)."""
    data = tasks8[0]
    assert data["test"] == "dwell" and data["dwell"] == 8 and data["case"] == "constant delta"
    assert data["start"] == "pieces" and without_times(data["gains"]) == without_times([_as_json(dwell_row8)])
    g = data["gains"][0]
    assert {"delta_min", "delta_max", "unstable_min", "unstable_max"} <= set(g)
    assert g["unstable_min"] < g["delta_min"] < 0 < g["delta_max"] < g["unstable_max"]
    assert g["spectral_min"] <= g["unstable_min"] + 0.01 and g["unstable_max"] <= g["spectral_max"] + 0.01
    for side in ("min", "max"):   # each destabilising signal is one the law produces, and it grows (matrix_power)
        w = g[f"unstable_{side}_signal"]
        A1, A2 = loop_polytope(ControllerDesign.paper(8, 4.0)).at(w["delta"])
        if w["kind"] == "cycle":
            assert w["closed"] >= 8 and w["open"] >= 1
            M = np.linalg.matrix_power(A2, w["closed"]) @ np.linalg.matrix_power(A1, w["open"])
            growth = np.max(np.abs(np.linalg.eigvals(M))) ** (1.0 / (w["open"] + w["closed"]))
        else:  # a run that never ends
            growth = max(np.max(np.abs(np.linalg.eigvals(A))) for A in (A1, A2))
        assert growth > 1.0 and growth == pytest.approx(w["growth"], rel=1e-9)


@ROWS8
@pytest.mark.slow
@pytest.mark.parametrize("interior", [[], ["--dwell-interior"]])
def test_lmi_map_dwell_as_cached_tasks_gives_the_serial_rows(tmp_path, without_times, dwell_row8, tasks8, interior):
    """The row as a cached task is the serial row (:func:`dwell_gain_row`, the session fixture without
    ``--dwell-interior``, else the serial command, whose JSON has the fields of the cached task's), and
    is read back from the cache."""
    if interior:
        cached = _cached_runs(tmp_path, interior)
        assert main(COARSE_ARGS + interior + ["--json", str(tmp_path / "serial.json")]) == 0
        serial = json.loads((tmp_path / "serial.json").read_text())
        fields = lambda run: {k: v for k, v in run.items() if k not in ("gains", "best", "seconds")}  # noqa: E731
        assert fields(serial) == fields(cached[0]) and serial["best"] == cached[0]["best"]
    else:
        cached = tasks8
        serial = {"interior": False, "path": None, "gains": [_as_json(dwell_row8)]}
    runs = cached + [serial]
    rows = [without_times(run["gains"]) for run in runs]
    assert rows[0] == rows[1] == rows[2]
    assert runs[0]["gains"] == runs[1]["gains"]                  # read back exactly, times included
    assert all(run["interior"] is bool(interior) and run["gains"][0]["interior"] is bool(interior) for run in runs)
    assert all(run["path"] is None and run["gains"][0]["path"] is None for run in runs)


@pytest.mark.parametrize("extra, words", [
    (["--dwell", "0"], ["--dwell", "[1, 1000]"]),
    (["--h-min", "0"], ["--h-min", "(0, 0.1]"]),
    (["--h-min", "nan"], ["--h-min"]),
    (["--budget", "-1"], ["--budget", "> 0"]),
    (["--backend", "kyp"], ["--backend", "does not apply to --test dwell"]),
    (["--margin", "1e-12"], ["margin", "[1e-09, 1)"]),
    (["--dwell-start", "middle"], ["--dwell-start", "invalid choice", "quadratic", "zero"]),
    (["--dwell-form", "cycle"], ["--dwell-form", "invalid choice", "'auto+cycles'", "'cycles'"]),
    (["--dwell-path", "auto"], ["--dwell-path", "invalid choice", "'gc'", "'cycles'"]),
])
def test_dwell_bad_input_is_one_line(tmp_path, capsys, extra, words):
    with pytest.raises(SystemExit) as exc:
        main(["lmi-map", "--test", "dwell", "--N", "7", "--gains", "4", "--json", str(tmp_path / "x.json")] + extra)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("repswitch lmi-map: error: ")
    for w in words:
        assert w in err[0]
    assert not (tmp_path / "x.json").exists()


def test_the_stored_dwell_rows_are_bracketed_by_signals_that_grow():
    """data/dwell_c4.json (N = 15 and 125, C = 4): each destabilising signal, rebuilt here with
    matrix_power, is one the law can produce and grows at its delta; the certified interval
    contains the one-sided bounds of (16) and lies strictly inside the destabilising bounds."""
    from repswitch.io.traces import load_measurement

    for n, row in load_measurement("dwell_c4")["values"]["rows"].items():
        N = int(n)
        modes = loop_polytope(ControllerDesign.paper(N, 4.0), gain_at="input")
        assert row["unstable_min"] < row["delta_min"] <= row["certified_min"] < 0
        assert 0 < row["certified_max"] <= row["delta_max"] < row["unstable_max"]
        for side in ("min", "max"):
            w = row[f"unstable_{side}_signal"]
            A1, A2 = modes.at(w["delta"])
            if w["kind"] == "cycle":
                assert w["closed"] >= N and w["open"] >= 1
                M = np.linalg.matrix_power(A2, w["closed"]) @ np.linalg.matrix_power(A1, w["open"])
                growth = np.max(np.abs(np.linalg.eigvals(M))) ** (1.0 / (w["open"] + w["closed"]))
            else:  # a run that never ends
                growth = max(np.max(np.abs(np.linalg.eigvals(A))) for A in (A1, A2))
            assert growth > 1.0 and growth == pytest.approx(w["growth"], rel=1e-9)


@PATH_MAP8
@pytest.mark.slow
def test_the_path_phase_extends_the_chain_pieces_for_a_constant_delta(path_map8):
    """N = 8, C = 8.5, gc, h_min 1e-3 (the session fixture ``path_map8``): the path phase of the gc graph
    (interpolated frozen certificates, constant delta) replaces its chain pieces and continues both
    sides from the pieces of (16) to where the frozen gc test stops, short of the law's destabilising cycles."""
    with pytest.raises(ValueError, match="path must be None or one of"):
        DwellSettings(form="gc", path="auto")
    data = path_map8
    row = data["gains"][0]
    assert data["path"] == "gc" and row["path"] == "gc" and row["C"] == 8.5
    modes = loop_polytope(ControllerDesign.paper(8, 8.5), gain_at="input")
    for side, sign in (("min", -1), ("max", 1)):
        *before, path = row[f"phases_{side}"]
        assert [ph["graph"] for ph in before] == ["quadratic"]
        assert path["kind"] == "path" and path["graph"] == "gc" and path["pieces"] >= 3
        assert sign * path["bound"] > sign * before[-1]["bound"] + 0.002 and path["bound"] == row[f"delta_{side}"]
        assert "frozen test" in path["stop"] and path["segments"] >= path["pieces"]
        assert sign * row[f"delta_{side}"] < sign * row[f"unstable_{side}"]
        assert not dwell_worst_sequence(modes, row[f"delta_{side}"], 8).destabilising


@pytest.mark.slow
def test_a_path_of_another_graph_starts_from_the_last_gc_certificate(monkeypatch, rebuilt_conditions, eig_margin):
    """path="runs" after the gc pieces: each side's path phase runs the runs graph from where the gc
    pieces stop, started from the gc phase's last certificate as runs nodes (a gc certificate is a
    runs certificate: re-checked on the runs conditions rebuilt at that bound), and its bound is
    the side's.  The walk itself is replaced by a stub that records its arguments and certifies nine tenths of
    the way to the limit (the falsification scan of the row starts there)."""
    calls = []

    def path_interval(test, side, limit, certified, budget=None, progress=None, seed=None, record=None):
        calls.append((test, side, certified, limit, seed))
        end = side * (certified + 0.9 * (limit - certified))
        return PathCover(end, end, [(side * certified, end)], 1, 0.0, "stub", 2, [1e-3])

    monkeypatch.setattr(maps_dwell, "path_interval", path_interval)
    row = dwell_row(ControllerDesign.paper(8, 4.0), DwellSettings(path="runs", **COARSE))
    for (test, side, certified, limit, seed), key in zip(calls, ("max", "min")):
        gc, path = row[f"phases_{key}"]
        assert (gc["graph"], path["graph"], path["kind"]) == ("gc", "runs", "path") and path["stop"] == "stub"
        assert test.graphs[0].form == "runs" and side == (1.0 if key == "max" else -1.0)
        assert certified == pytest.approx(abs(gc["bound"]))
        assert row[f"delta_{key}"] == side * (certified + 0.9 * (limit - certified))
        assert len(seed) == 4 and all(np.array_equal(P, seed[0]) for P in seed[:3])   # P_o, P_o, P_o, P_c
        assert eig_margin(seed, rebuilt_conditions(test.graphs[0], test.modes, gc["bound"])) > 0
    assert len(calls) == 2


@ROWS8
@pytest.mark.slow
def test_certified_nominal_only_with_a_certificate_at_zero(tmp_path, capsys, dwell_row8):
    """``--gains 1e-12`` (at ``N = 7``, the smallest loop): the loop is marginal at ``delta = 0`` (an integrator
    the gain hardly closes), no test certifies it, and the row says so (the quadratic map says the same for that
    gain); ``C = 4`` is certified."""
    assert dwell_row8["certified_nominal"] is True and dwell_row8["quadratic"]["nominal"] is True
    out = tmp_path / "d.json"
    # --budget only cuts the phases short (the row's content then depends on the machine's speed); what is
    # asserted does not: no phase certifies a loop that is marginal at delta = 0, however long it searches
    assert main(["lmi-map", "--test", "dwell", "--N", "7", "--gains", "1e-12", "--budget", "1", "--h-min", "0.05",
                 "--tol", "0.01", "--dwell-form", "gc", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    tiny = data["gains"][0]
    assert tiny["certified_nominal"] is False and tiny["quadratic"]["nominal"] is False and data["best"] is None
    assert (tiny["delta_min"], tiny["delta_max"]) == (0.0, 0.0)
    assert "certified [" not in capsys.readouterr().err
