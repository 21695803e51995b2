"""CLI faults of issue 10 (items 1, 6, 7): no destroyed input, no diverged run written, no traceback.

Every case runs ``repswitch.cli.main`` on copies of the traces in ``tmp_path`` and checks the
exit code, a one-line message naming the parameter, and that no file was written or changed.
"""
import hashlib
import json
import os
import shutil

import pytest

import repswitch.cli.simulate as cli_simulate
from repswitch.cli import main
from repswitch.io.output import atomic_open, check_output_path, dumps, write_json
from repswitch.io.paths import data_dir

DATA = data_dir()
TRACE = "open_loop_human"


def _snapshot(folder):
    """``{name: (sha256, mtime_ns)}`` of every file under ``folder``."""
    return {str(p.relative_to(folder)): (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture
def work(tmp_path):
    for suffix in (".csv", ".json"):
        shutil.copy(DATA / f"{TRACE}{suffix}", tmp_path / f"{TRACE}{suffix}")
    return tmp_path


def _replay(*extra):
    return ["replay", "--trace", "{dir}/" + TRACE + ".csv", *extra]


# (argv with {dir} for tmp_path, expected exit code, words the one-line message must contain)
BAD = [
    # item 1: the output would destroy an input or cannot be written
    (_replay("--out", "{dir}/" + TRACE + ".csv"), 2, ["--out", "input", TRACE + ".csv"]),
    (_replay("--out", "{dir}/" + TRACE + ".json"), 2, ["--out", "sidecar", TRACE + ".json"]),
    (_replay("--out", "{dir}/./sub/../" + TRACE + ".csv"), 2, ["--out", "input"]),
    (_replay("--out", "{dir}/missing/out.csv"), 2, ["--out", "does not exist"]),
    (_replay("--out", "{dir}"), 2, ["--out", "directory"]),
    (_replay("--out", str(DATA / "new_output.csv")), 2, ["--out", "data directory"]),
    (["simulate", "--out", str(DATA / "fig13a_prc.csv")], 2, ["--out", "data directory"]),
    (["simulate", "--out", "{dir}/missing/out.csv"], 2, ["--out", "does not exist"]),
    (["lmi-map", "--N", "7", "--gains", "4", "--json", "{dir}/missing/m.json"], 2, ["--json", "does not exist"]),
    (["certify", "--N", "7", "--json", str(DATA / "c.json")], 2, ["--json", "data directory"]),
    # item 6: diverged runs
    (["simulate", "--C", "-400", "--out", "{dir}/sim.csv"], 2, ["diverged", "--C -400", "--delta", "--noise-std"]),
    (["simulate", "--noise-std", "1e308", "--out", "{dir}/sim.csv"], 2, ["diverged", "--noise-std 1e+308"]),
    (["simulate", "--C", "40", "--out", "{dir}/sim.csv"], 2, ["unstable", "--C 40"]),
    (["simulate", "--delta", "3", "--out", "{dir}/sim.csv"], 2, ["unstable", "--delta 3"]),
    (_replay("--delta", "5", "--out", "{dir}/rep.csv"), 2, ["diverged", "--delta 5", "--noise-std"]),
    # item 7: argparse types and ranges
    (["lmi-map", "--gains", "a,b", "--json", "{dir}/m.json"], 2, ["--gains", "comma-separated", "'a,b'"]),
    (["lmi-map", "--gains", ",", "--json", "{dir}/m.json"], 2, ["--gains", "at least one"]),
    (["lmi-map", "--gains", "1,nan", "--json", "{dir}/m.json"], 2, ["--gains", "finite"]),
    (["lmi-map", "--N", "7", "--gains", "4", "--tol", "10", "--json", "{dir}/m.json"], 2, ["--tol", "(0, 0.1]"]),
    (["lmi-map", "--N", "7", "--gains", "4", "--tol", "0", "--json", "{dir}/m.json"], 2, ["--tol", "(0, 0.1]"]),
    (["lmi-map", "--N", "7", "--gains", "4", "--tol", "-1e-3", "--json", "{dir}/m.json"], 2, ["--tol"]),
    (["lmi-map", "--N", "7", "--gains", "4", "--tol", "inf", "--json", "{dir}/m.json"], 2, ["--tol"]),
    (["lmi-map", "--N", "7", "--gains", "4", "--method", "linear", "--step", "5", "--json", "{dir}/m.json"], 2,
     ["--step", "(0, 0.1]"]),
    # issue 12 item 4: the map as tasks
    (["lmi-map", "--N", "7", "--gains", "4", "--workers", "0", "--json", "{dir}/m.json"], 2, ["--workers", "[1, 64]"]),
    (["lmi-map", "--N", "7", "--gains", "4", "--workers", "65", "--json", "{dir}/m.json"], 2, ["--workers", "[1, 64]"]),
    (["lmi-map", "--N", "7", "--gains", "4", "--scheduler", "nowhere", "--json", "{dir}/m.json"], 2,
     ["--scheduler", "host:port"]),
    (["lmi-map", "--N", "7", "--gains", "4", "--scheduler", "tcp://127.0.0.1:8786", "--workers", "2", "--json",
      "{dir}/m.json"], 2, ["--workers", "--scheduler"]),
    (["lmi-map", "--N", "7", "--gains", "4", "--cache", "{dir}/" + TRACE + ".csv", "--json", "{dir}/m.json"], 2,
     ["--cache", "not a directory"]),
    (["lmi-map", "--N", "7", "--gains", "4", "--cache", "{dir}/missing/cache", "--json", "{dir}/m.json"], 2,
     ["--cache", "does not exist"]),
]


@pytest.mark.parametrize("argv, code, words", BAD, ids=[" ".join(a[:1] + a[-4:-2]) + f"#{i}" for i, (a, _, _) in
                                                          enumerate(BAD)])
def test_bad_input_is_one_line_and_writes_nothing(work, capsys, argv, code, words):
    before, data_before = _snapshot(work), _snapshot(DATA)
    argv = [a.replace("{dir}", str(work)) for a in argv]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == code
    err = capsys.readouterr().err.strip().splitlines()
    line = err[-1]                                   # certify / lmi-map may print progress lines first
    assert line.startswith(f"repswitch {argv[0]}: error: "), err
    assert "Traceback" not in "\n".join(err)
    for word in words:
        assert word in line, (word, line)
    assert _snapshot(work) == before                 # nothing written, nothing changed, no temporary left
    assert _snapshot(DATA) == data_before


def test_a_good_replay_writes_beside_the_input(work, capsys):
    before = _snapshot(work)
    assert main(["replay", "--trace", str(work / f"{TRACE}.csv"), "--out", str(work / "out.csv")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["rms_after_px"] < summary["rms_before_px"]
    after = _snapshot(work)
    assert set(after) == set(before) | {"out.csv"}
    assert {k: after[k] for k in before} == before


@pytest.mark.parametrize("exc, code, words", [
    (OSError(28, "No space left on device", "sim.csv"), 2, ["No space left on device", "sim.csv"]),
    (PermissionError(13, "Permission denied", "/x/sim.csv"), 2, ["Permission denied"]),
    (MemoryError("Unable to allocate 30 GiB"), 2, ["out of memory", "30 GiB"]),
    (MemoryError(), 2, ["out of memory"]),
    (KeyboardInterrupt(), 130, ["interrupted"]),
])
def test_os_and_memory_errors_are_one_line(monkeypatch, work, capsys, exc, code, words):
    def boom(*args, **kwargs):
        raise exc

    monkeypatch.setattr(cli_simulate, "simulate", boom)
    before = _snapshot(work)
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--out", str(work / "sim.csv")])
    assert info.value.code == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("repswitch simulate: "), err
    for word in words:
        assert word in err[0]
    assert _snapshot(work) == before


def test_a_failed_write_leaves_the_old_file_and_no_temporary(monkeypatch, work, capsys):
    """Disk full in the middle of to_csv: the previous output stays intact, exit 2, no half file."""
    out = work / "sim.csv"
    out.write_text("previous result\n")
    before = _snapshot(work)
    real_fdopen = os.fdopen

    class Full:
        def __init__(self, fh):
            self.fh, self.n = fh, 0

        def write(self, text):
            self.n += 1
            if self.n > 100:
                raise OSError(28, "No space left on device")
            return self.fh.write(text)

        def __getattr__(self, name):
            return getattr(self.fh, name)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return self.fh.__exit__(*exc)

    monkeypatch.setattr("repswitch.io.output.os.fdopen", lambda *a, **k: Full(real_fdopen(*a, **k)))
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--out", str(out)])
    assert exc.value.code == 2
    assert "No space left on device" in capsys.readouterr().err
    assert _snapshot(work) == before


def test_atomic_open_replaces_and_keeps_the_mode(tmp_path):
    target = tmp_path / "a.txt"
    target.write_text("old")
    target.chmod(0o640)
    with atomic_open(target) as fh:
        fh.write("new")
        assert target.read_text() == "old"           # not visible before the rename
    assert target.read_text() == "new" and (target.stat().st_mode & 0o777) == 0o640
    with pytest.raises(RuntimeError):
        with atomic_open(target) as fh:
            fh.write("half")
            raise RuntimeError("stop")
    assert target.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_json_never_holds_nan(tmp_path):
    obj = {"a": float("nan"), "b": [float("inf"), -float("inf"), 1.5], "c": {"d": 2}}
    assert json.loads(dumps(obj)) == {"a": None, "b": [None, None, 1.5], "c": {"d": 2}}
    write_json(tmp_path / "x.json", obj)
    text = (tmp_path / "x.json").read_text()
    assert "NaN" not in text and "Infinity" not in text


def test_check_output_path_accepts_a_new_file(tmp_path):
    assert check_output_path(tmp_path / "new.csv", inputs=[tmp_path / "in.csv"]) == tmp_path / "new.csv"


def test_workers_without_dask_say_how_to_install(monkeypatch, work, capsys):
    from repswitch.robustness.maps import distributed

    def missing():
        raise ImportError(f"Dask is not installed; {distributed.INSTALL_HINT}")

    monkeypatch.setattr(distributed, "dask_distributed", missing)
    before = _snapshot(work)
    with pytest.raises(SystemExit) as exc:
        main(["lmi-map", "--N", "7", "--gains", "4", "--workers", "2", "--json", str(work / "m.json")])
    assert exc.value.code == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith("repswitch lmi-map: error: --workers 2 needs Dask") and "pip install 'repswitch[parallel]'" in line
    assert _snapshot(work) == before
