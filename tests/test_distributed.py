"""The Fig. 8 map as tasks (repswitch.robustness.maps.distributed, issue 12 item 4): same rows as the serial
``region.gain_map`` in this process and on a LocalCluster of 2 workers; the per-task cache resumes an
interrupted map and recomputes a tampered file."""
import json

import pytest

from repswitch.design import ControllerDesign
from repswitch.robustness.maps import distributed as dist
from repswitch.robustness.maps.region import gain_map

N, GAINS = 15, (4.0, 8.0)


def _same(rows, reference):
    """Every field but the wall time is identical (``seconds``: sum of task times vs wall time)."""
    strip = lambda rs: [{k: v for k, v in r.items() if k != "seconds"} for r in rs]  # noqa: E731
    assert strip(rows) == strip(reference)
    assert [list(r) for r in rows] == [list(r) for r in reference]  # same keys, same order


@pytest.fixture(scope="module")
def serial():
    return gain_map(N, GAINS, gain_at="output")


def test_in_process_tasks_give_the_serial_rows(serial, tmp_path):
    run = dist.run_map(N, GAINS, ("output",), cache=tmp_path, progress=False)
    _same(run.rows["output"], serial)
    assert run.computed == len(run.tasks) == 3 * len(GAINS)
    assert len(list(tmp_path.glob("*.json"))) == 3 * len(GAINS)


def test_cache_resumes_and_recomputes_a_tampered_file(serial, tmp_path):
    part = dist.run_map(N, GAINS[:1], ("output",), cache=tmp_path, progress=False)  # an "interrupted" map
    assert part.computed == 3
    whole = dist.run_map(N, GAINS, ("output",), cache=tmp_path, progress=False)
    assert whole.computed == 3 and [t["status"] for t in whole.tasks[:3]] == ["hit"] * 3
    _same(whole.rows["output"], serial)
    again = dist.run_map(N, GAINS, ("output",), cache=tmp_path, progress=False)
    assert again.computed == 0
    _same(again.rows["output"], serial)
    legs = {tuple(json.loads(f.read_text())["legs"]): f for f in sorted(tmp_path.glob("*.json"))}
    record = json.loads(legs["upper",].read_text())
    record["result"]["b"] += 0.1                       # a wrong bound: the checksum no longer matches
    legs["upper",].write_text(json.dumps(record))
    legs["diagonal",].write_text("{ truncated")        # and a file cut short
    healed = dist.run_map(N, GAINS, ("output",), cache=tmp_path, progress=False)
    assert sorted(t["status"] for t in healed.tasks if t["computed"]) == ["corrupt", "corrupt"]
    _same(healed.rows["output"], serial)
    assert dist.run_map(N, GAINS, ("output",), cache=tmp_path, progress=False).computed == 0


def test_screened_tasks_give_the_serial_screened_rows_and_the_bisections_bounds(serial, tmp_path):
    rows = gain_map(N, GAINS, method="screened", gain_at="output")
    run = dist.run_map(N, GAINS, ("output",), method="screened", cache=tmp_path, progress=False)
    _same(run.rows["output"], rows)
    for a, b in zip(rows, serial):
        assert a["delta_min"] == pytest.approx(b["delta_min"], abs=0.001)
        assert a["delta_max"] == pytest.approx(b["delta_max"], abs=0.001)
    with pytest.raises(ValueError, match="method 'screened' needs the kyp backend"):
        dist.run_map(N, GAINS, ("output",), method="screened", backend="cvxpy", progress=False)


def test_the_key_names_everything_that_determines_a_task():
    job = dist._job(N, 4.0, "input", None, "quadratic", "kyp", 1e-6, "bisection", 0.025, 0.001, {})
    key = dist.task_key(job, ["diagonal"], None)
    for change in ({"N": 16}, {"C": 4.5}, {"gain_at": "output"}, {"margin": 1e-7}, {"tol": 0.002},
                   {"backend": "cvxpy"}, {"options": {"points": 100}}):
        assert dist.task_key(dict(job, **change), ["diagonal"], None) != key, change
    assert dist.task_key(job, ["lower"], None) != key
    assert set(dist.code_version()) >= {"repswitch", "source_sha256", "numpy", "scipy", "cvxpy"}


def test_unsplittable_backend_runs_one_task_per_gain():
    job = dist._job(N, 4.0, "input", None, "switched", "first-order", 1e-6, "bisection", 0.025, 0.001, {})
    assert dist._chain(job) == [list(dist.LEGS)]


def test_a_local_cluster_of_two_workers_gives_the_serial_rows(serial, tmp_path):
    pytest.importorskip("distributed")
    with dist.connect(workers=2) as client:
        env = client.run(lambda: __import__("os").environ.get("OPENBLAS_NUM_THREADS"))
        assert len(env) == 2 and set(env.values()) == {"1"}
        run = dist.run_map(N, GAINS, ("output",), client=client, cache=tmp_path, progress=False)
        _same(run.rows["output"], serial)
        assert run.computed == 3 * len(GAINS)
        again = dist.run_map(N, GAINS, ("output",), client=client, cache=tmp_path, progress=False)
        assert again.computed == 0
        _same(again.rows["output"], serial)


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

    test = MultiplierTest(loop_polytope(ControllerDesign.paper(N, 4.0)))
    assert test.state() == {"last_eta": None, "warm": False}
    with pytest.raises(ValueError, match="last_eta"):
        test.restore({"last_eta": 0.5, "warm": False})
    test.restore({"last_eta": 1e-6, "warm": True})  # primes the multiplier programme
    assert test.state() == {"last_eta": 1e-6, "warm": True}


# the dwell-time rows as tasks: a small, fast configuration (Geromel-Colaneri graph, coarse pieces)
DWELL = dict(form="gc", h_min=0.05, tol=0.01)


@pytest.fixture(scope="module")
def dwell_serial():
    from repswitch.robustness.maps.dwell import dwell_map

    return dwell_map(8, [4.0], **DWELL)


def test_dwell_rows_as_tasks_are_the_serial_rows_and_resume_from_the_cache(dwell_serial, tmp_path,
                                                                          without_times):
    run = dist.run_dwell_grid([8], [4.0], cache=tmp_path, progress=False, **DWELL)
    assert list(run.rows) == [8] and run.computed == 1
    assert without_times(run.rows[8]) == without_times(dwell_serial)
    row = run.rows[8][0]
    assert row["certified_nominal"]
    assert row["unstable_min"] < row["delta_min"] < 0 < row["delta_max"] < row["unstable_max"]
    again = dist.run_dwell_grid([8], [4.0], cache=tmp_path, progress=False, **DWELL)
    assert again.computed == 0 and again.rows == run.rows       # read back exactly, times included
    other = dist.run_dwell_grid([8], [4.0], cache=tmp_path, progress=False, **dict(DWELL, h_min=0.04))
    assert other.computed == 1                                   # another setting is another task


def test_dwell_rows_on_a_local_cluster_are_the_serial_rows(dwell_serial, tmp_path, without_times):
    pytest.importorskip("distributed")
    with dist.connect(workers=2) as client:
        run = dist.run_dwell_grid([8], [4.0], client=client, cache=tmp_path, progress=False, **DWELL)
    assert without_times(run.rows[8]) == without_times(dwell_serial)
    assert run.expected_wall(64) == pytest.approx(run.tasks[0]["seconds"])


def test_a_dwell_grid_needs_periods_and_gains():
    with pytest.raises(ValueError, match="Ns and gains"):
        dist.run_dwell_grid([], [4.0], progress=False)
    with pytest.raises(ValueError, match="N"):
        dist.run_dwell_grid([0], [4.0], progress=False)
