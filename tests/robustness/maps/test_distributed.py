"""The Fig. 8 map as tasks (repswitch.robustness.maps.distributed): same rows as the serial
``region.gain_map`` in this process and on a LocalCluster (a worker process); the per-task cache resumes an
interrupted map and recomputes a tampered file; a map of any design is the direct calls on its per-gain
designs; the cache key changes with every module of the package."""
import json
import os
import shutil
from dataclasses import replace
from pathlib import Path

import pytest

import repswitch
from repswitch import closedloop
from repswitch import design as design_module
from repswitch.design import ControllerDesign
from repswitch.filters import unit_q
from repswitch.plants import DiscretePlant
from repswitch.robustness.maps import distributed as dist
from repswitch.robustness.maps.dwell import DwellSettings, dwell_gain_row
from repswitch.robustness.maps.region import MapSettings, gain_map
from repswitch.switching import SwitchingLaw

#: every test of the module runs on one xdist worker, so the module's one LocalCluster is started once (with the
#: tests of maps/test_dwell.py that read the session fixture dwell_row8, tests/robustness/conftest.py)
pytestmark = pytest.mark.xdist_group("dwell-rows-n8")

N, GAINS = 8, (4.0, 8.0)
DESIGN = ControllerDesign.paper(N)
#: a coarse bisection: the rows as tasks must equal the serial rows at any tolerance
COARSE = MapSettings(tol=0.02)
#: Another design: another model (one zero, one sample less of delay), another Q.
OTHER = ControllerDesign(DiscretePlant(b=[0.03, 0.01], a=[1.0, -1.0], d=3, Ts=0.04), 9, q=unit_q())


def _same(rows, reference):
    """Every field but the wall time is identical (``seconds``: sum of task times vs wall time)."""
    strip = lambda rs: [{k: v for k, v in r.items() if k != "seconds"} for r in rs]  # noqa: E731
    assert strip(rows) == strip(reference)
    assert [list(r) for r in rows] == [list(r) for r in reference]  # same keys, same order


@pytest.fixture(scope="module")
def client():
    """A LocalCluster of one worker process (every task and its state pickled to it and back),
    started once for the module (its tests are ``slow``: a worker process importing the package
    costs more than the rows it computes)."""
    pytest.importorskip("distributed")
    with dist.connect(workers=1) as client:
        yield client


@pytest.fixture(scope="module")
def serial():
    return gain_map(DESIGN, GAINS, COARSE, gain_at="output")


@pytest.mark.slow
def test_in_process_tasks_give_the_serial_rows(serial, tmp_path):
    run = dist.run_map(DESIGN, GAINS, ("output",), COARSE, cache=tmp_path, progress=False)
    _same(run.rows["output"], serial)
    assert run.computed == len(run.tasks) == 3 * len(GAINS)
    assert len(list(tmp_path.glob("*.json"))) == 3 * len(GAINS)


@pytest.mark.slow
def test_cache_resumes_and_recomputes_a_tampered_file(serial, tmp_path):
    part = dist.run_map(DESIGN, GAINS[:1], ("output",), COARSE, cache=tmp_path, progress=False)  # an "interrupted" map
    assert part.computed == 3
    whole = dist.run_map(DESIGN, GAINS, ("output",), COARSE, cache=tmp_path, progress=False)
    assert whole.computed == 3 and [t["status"] for t in whole.tasks[:3]] == ["hit"] * 3
    _same(whole.rows["output"], serial)
    again = dist.run_map(DESIGN, GAINS, ("output",), COARSE, cache=tmp_path, progress=False)
    assert again.computed == 0
    _same(again.rows["output"], serial)
    legs = {tuple(json.loads(f.read_text())["legs"]): f for f in sorted(tmp_path.glob("*.json"))}
    record = json.loads(legs["upper",].read_text())
    record["result"]["b"] += 0.1                       # a wrong bound: the checksum no longer matches
    legs["upper",].write_text(json.dumps(record))
    legs["diagonal",].write_text("{ truncated")        # and a file cut short
    healed = dist.run_map(DESIGN, GAINS, ("output",), COARSE, cache=tmp_path, progress=False)
    assert sorted(t["status"] for t in healed.tasks if t["computed"]) == ["corrupt", "corrupt"]
    _same(healed.rows["output"], serial)
    assert dist.run_map(DESIGN, GAINS, ("output",), COARSE, cache=tmp_path, progress=False).computed == 0


@pytest.mark.slow
def test_screened_tasks_give_the_serial_screened_rows_and_the_bisections_bounds(serial, tmp_path):
    screened = replace(COARSE, method="screened")
    rows = gain_map(DESIGN, GAINS, screened, gain_at="output")
    run = dist.run_map(DESIGN, GAINS, ("output",), screened, cache=tmp_path, progress=False)
    _same(run.rows["output"], rows)
    for a, b in zip(rows, serial):
        assert a["delta_min"] == pytest.approx(b["delta_min"], abs=COARSE.tol)
        assert a["delta_max"] == pytest.approx(b["delta_max"], abs=COARSE.tol)
    with pytest.raises(ValueError, match="method 'screened' needs the kyp backend"):
        dist.run_map(DESIGN, GAINS, ("output",), MapSettings(method="screened", backend="cvxpy"), progress=False)


@pytest.mark.slow
def test_a_map_of_another_design_is_the_direct_calls(tmp_path):
    """Both realisations, one gain (other than the design's: the row is that of the gain's design; maps of
    several gains as tasks: test_in_process_tasks_give_the_serial_rows)."""
    settings = MapSettings(tol=0.01)
    assert OTHER.C != 2.0
    run = dist.run_map(OTHER, [2.0], ("input", "output"), settings, cache=tmp_path, progress=False)
    for gain_at in ("input", "output"):
        direct = [gain_map(replace(OTHER, C=2.0), [2.0], settings, gain_at)[0]]
        _same(run.rows[gain_at], direct)
        assert all(r["certified_nominal"] and r["delta_min"] < 0 < r["delta_max"] for r in direct)
    assert run.rows["input"] != run.rows["output"]


def _task(design=DESIGN, gain_at="input", **settings):
    return dist.MapTask(design, gain_at, MapSettings(**dict({"backend": "kyp"}, **settings)))


def test_the_key_names_everything_that_determines_a_task():
    key = dist.task_key(_task(), ["diagonal"], None)
    assert dist.task_key(_task(ControllerDesign.paper(N)), ["diagonal"], None) == key   # another, equal design
    for change in (_task(replace(DESIGN, N=N + 1)), _task(replace(DESIGN, C=4.5)), _task(replace(DESIGN, q=unit_q())),
                   _task(replace(DESIGN, model=OTHER.model)), _task(gain_at="output"), _task(margin=1e-7),
                   _task(tol=0.002), _task(backend="cvxpy"), _task(options={"points": 100}),
                   _task(replace(DESIGN, switching=SwitchingLaw(DESIGN.sigma, gate="memory")))):
        assert dist.task_key(change, ["diagonal"], None) != key, change
    assert dist.task_key(_task(), ["lower"], None) != key
    assert set(dist.code_version()) >= {"repswitch", "source_sha256", "numpy", "scipy", "cvxpy", "clarabel", "scs",
                                        "control"}


@pytest.mark.parametrize("module", ["robustness/quadratic/riccati.py", "robustness/dwell/extended.py", "design.py",
                                    "switching.py"])
def test_the_key_changes_with_any_module_of_the_package(module, tmp_path, monkeypatch):
    package = Path(repswitch.__file__).parent
    copy = tmp_path / "repswitch"
    shutil.copytree(package, copy, ignore=shutil.ignore_patterns("__pycache__"))
    version = dist.code_version()
    assert dist.source_digest(copy) == dist.source_digest(package) == version["source_sha256"]
    key = dist.task_key(_task(), ["diagonal"], None)
    monkeypatch.setattr(dist, "code_version", lambda: dict(version, source_sha256=dist.source_digest(copy)))
    assert dist.task_key(_task(), ["diagonal"], None) == key                # an unchanged copy: the same key
    source = bytearray((copy / module).read_bytes())
    source[len(source) // 2] ^= 0x01                                        # one byte of one module
    (copy / module).write_bytes(bytes(source))
    assert dist.task_key(_task(), ["diagonal"], None) != key


def test_unsplittable_backend_runs_one_task_per_gain():
    assert dist._chain(_task(kind="switched", backend="first-order")) == [list(dist.LEGS)]


def test_without_dask_the_message_says_how_to_install(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_dask(name, *args, **kwargs):
        if name == "distributed" or name.startswith("distributed."):
            raise ImportError(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    with pytest.raises(ImportError, match=r"pip install 'repswitch\[parallel\]'"):
        with dist.connect(workers=2):
            pass


def test_a_test_state_is_checked_and_restored():
    from repswitch.robustness import MultiplierTest, loop_polytope

    test = MultiplierTest(loop_polytope(replace(DESIGN, C=4.0)))
    assert test.state() == {"last_eta": None, "warm": False}
    with pytest.raises(ValueError, match="last_eta"):
        test.restore({"last_eta": 0.5, "warm": False})
    test.restore({"last_eta": 1e-6, "warm": True})  # primes the multiplier programme
    assert test.state() == {"last_eta": 1e-6, "warm": True}


# the dwell-time rows as tasks: a small, fast configuration (Geromel-Colaneri graph, coarse pieces), that of the
# session fixtures dwell_row8, the serial row of N = 8, C = 4, and dwell_tasks8, the same row as a cached task
# (tests/robustness/conftest.py, with the dwell given: DWELL8)
DWELL = DwellSettings(form="gc", h_min=0.05, tol=0.01)
DWELL8 = replace(DWELL, dwell=N)


@pytest.mark.slow
def test_dwell_rows_as_tasks_are_the_serial_rows_and_resume_from_the_cache(dwell_row8, dwell_tasks8, without_times):
    run, cache = dwell_tasks8
    assert list(run.rows) == [8] and run.computed == 1
    assert without_times(run.rows[8]) == without_times([dwell_row8])
    row = run.rows[8][0]
    assert row["certified_nominal"]
    assert row["unstable_min"] < row["delta_min"] < 0 < row["delta_max"] < row["unstable_max"]
    again = dist.run_dwell_grid(DESIGN, [8], [4.0], DWELL8, cache=cache, progress=False)
    assert again.computed == 0 and again.rows == run.rows       # read back exactly, times included
    assert run.expected_wall(64) == pytest.approx(run.tasks[0]["seconds"])
    key = dist.task_key(dist.DwellTask(replace(DESIGN, C=4.0), DWELL8), ["dwell"], None)
    assert [p.stem for p in cache.glob("*.json")] == [key]
    for other in (replace(DWELL8, h_min=0.04), DWELL):   # another setting, or the dwell left to N: another task
        assert dist.task_key(dist.DwellTask(replace(DESIGN, C=4.0), other), ["dwell"], None) != key


def test_a_dwell_grid_needs_periods_and_gains():
    with pytest.raises(ValueError, match="Ns and gains"):
        dist.run_dwell_grid(DESIGN, [], [4.0], progress=False)
    with pytest.raises(ValueError, match="N"):
        dist.run_dwell_grid(DESIGN, [0], [4.0], progress=False)


@pytest.mark.slow
def test_a_dwell_grid_of_another_design_is_the_direct_rows_each_building_its_loops_once(monkeypatch, without_times):
    builds = []

    def counted(design, delta, gain_at):
        builds.append((design.N, design.C, delta, gain_at))
        return closedloop.mode_matrices(design, delta, gain_at)

    monkeypatch.setattr(design_module, "mode_matrices", counted)
    run = dist.run_dwell_grid(OTHER, [5, 6], [4.0], DWELL, progress=False)   # short periods: small loops
    # per row, the loops of the polytope of each realisation (delta = 0, 1, -0.5), each built once
    assert sorted(builds) == sorted((n, 4.0, d, g) for n in (5, 6) for g in ("input", "output")
                                    for d in (0.0, 1.0, -0.5))
    direct = dwell_gain_row(replace(OTHER, N=6, C=4.0), DWELL)        # the row after another one
    assert without_times(run.rows[6]) == without_times([direct])
    for n in (5, 6):
        row = run.rows[n][0]
        assert row["certified_nominal"] and row["dwell"] == n
        assert row["unstable_min"] < row["delta_min"] < 0 < row["delta_max"] < row["unstable_max"]


@pytest.mark.slow
def test_a_cache_entry_that_is_a_directory_is_named_before_the_task_runs(tmp_path):
    dist.gain_map(DESIGN, [4.0], COARSE, cache=tmp_path)
    entries = sorted(tmp_path.glob("*.json"))
    assert entries
    for entry in entries:
        entry.unlink()
        entry.mkdir()
    with pytest.raises(ValueError, match=rf"cache entry {tmp_path}/[0-9a-f]{{64}}\.json is a directory"):
        dist.gain_map(DESIGN, [4.0], COARSE, cache=tmp_path)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]      # no temporary file left


# the cluster last: its worker process lives from the first of these tests to the end of the module
@pytest.mark.slow
def test_a_local_cluster_of_worker_processes_gives_the_serial_rows(client, serial, tmp_path):
    env = client.run(lambda: (__import__("os").getpid(), __import__("os").environ.get("OPENBLAS_NUM_THREADS")))
    assert len(env) == 1 and all(pid != os.getpid() and threads == "1" for pid, threads in env.values())
    run = dist.run_map(DESIGN, GAINS, ("output",), COARSE, client=client, cache=tmp_path, progress=False)
    _same(run.rows["output"], serial)
    assert run.computed == 3 * len(GAINS)
    again = dist.run_map(DESIGN, GAINS, ("output",), COARSE, client=client, cache=tmp_path, progress=False)
    assert again.computed == 0
    _same(again.rows["output"], serial)


@pytest.mark.slow
def test_dwell_rows_on_a_local_cluster_are_the_serial_rows(client, dwell_row8, dwell_tasks8, tmp_path, without_times):
    """The row task sent to the worker process and its row sent back (the worker reads it from a copy of the
    cache of ``dwell_tasks8``; a worker computing tasks:
    test_a_local_cluster_of_worker_processes_gives_the_serial_rows)."""
    computed, cache = dwell_tasks8
    shutil.copytree(cache, tmp_path / "cache")
    run = dist.run_dwell_grid(DESIGN, [8], [4.0], DWELL8, client=client, cache=tmp_path / "cache", progress=False)
    assert [t["status"] for t in run.tasks] == ["hit"] and run.rows == computed.rows
    assert without_times(run.rows[8]) == without_times([dwell_row8])
    assert run.expected_wall(64) == pytest.approx(run.tasks[0]["seconds"])
