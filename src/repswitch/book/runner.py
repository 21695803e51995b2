"""Run the paper's notebooks: jupytext (MyST ``.md`` -> ``.ipynb``) then papermill.

Every ``NN_name.md`` of the notebook folder is picked up, so nothing here lists them.  See
``CONTRIBUTING.md`` for the conventions: one cell tagged ``parameters`` whose defaults are the
paper's full settings, fast parameters in the front matter (``jupyter: repswitch:
fast_parameters: {...}``, which jupytext exposes as ``metadata["repswitch"]``), and a last
cell writing ``results_json`` into the working directory.

Reached through ``repswitch book run`` (:mod:`repswitch.cli.book`); every folder is passed
explicitly.  :func:`run_all` prints the wall time of each notebook and records
it in ``timings.json`` next to the executed notebooks (the book's status page reads it).
"""
from __future__ import annotations

import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path

from .._validate import check_finite
from ..io.output import check_file_name, check_output_dir, write_json

__all__ = ["notebook_paths", "read_notebook", "fast_parameters", "parameters_cell", "parameter_names",
           "parameter_defaults", "results_name", "results_path", "check_parameters", "parse_assignments",
           "check_notebook", "to_ipynb", "execute", "run_all", "NOTEBOOK_PATTERN", "TIMINGS"]

#: ``NN_name.md``: two digits, an underscore, a lowercase name.
NOTEBOOK_PATTERN = re.compile(r"^(\d\d)_[a-z0-9_]+$")
#: File of the notebooks' wall times that :func:`run_all` writes next to the executed notebooks.
TIMINGS = "timings.json"
#: Environment variables set to 1 (unless already set) for the notebook kernels.
BLAS_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def notebook_paths(directory: Path | str) -> list[Path]:
    """The notebooks ``NN_name.md`` present in ``directory``, in order."""
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise ValueError(f"notebook folder {directory}: is not a folder")
    if not directory.is_dir():
        raise ValueError(f"notebook folder not found: {directory}")
    return sorted(p for p in directory.glob("*.md") if NOTEBOOK_PATTERN.match(p.stem))


def read_notebook(md: Path | str):
    """The notebook object of a MyST Markdown notebook (jupytext)."""
    import jupytext

    try:
        return jupytext.read(Path(md), fmt="md:myst")
    except Exception as exc:  # jupytext raises its own MystMetadataParsingError, yaml errors, ...
        if isinstance(exc, OSError):
            raise
        lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        where = next((ln for ln in lines if ln.startswith("in ")), "")
        raise ValueError(f"{Path(md).name}: cannot read the notebook ({lines[0] if lines else type(exc).__name__}"
                         f"{'; ' + where if where else ''})") from None


def _repswitch_meta(nb) -> dict:
    return nb.metadata.get("repswitch") or nb.metadata.get("jupyter", {}).get("repswitch") or {}


def expected_seconds(nb) -> float:
    """The notebook's announced cost at full settings (front matter ``expected_seconds``, default 5 s):
    :func:`run_all` starts the longest first, so that two kernels finish together."""
    value = _repswitch_meta(nb).get("expected_seconds", 5.0)
    if check_finite(value, "expected_seconds") < 0:
        raise ValueError(f"expected_seconds must be >= 0, got {value!r}")
    return float(value)


def fast_parameters(nb) -> dict:
    """The fast parameters of a notebook (front matter ``jupyter: repswitch: fast_parameters``)."""
    fast = _repswitch_meta(nb).get("fast_parameters", {})
    if not isinstance(fast, dict):
        raise ValueError(f"fast_parameters must be a mapping, got {type(fast).__name__}")
    return dict(fast)


def parameters_cell(nb):
    """The cell tagged ``parameters`` (``ValueError`` unless there is exactly one)."""
    cells = [c for c in nb.cells if "parameters" in c.get("metadata", {}).get("tags", [])]
    if len(cells) != 1:
        raise ValueError(f"a notebook needs exactly one cell tagged 'parameters', found {len(cells)}")
    return cells[0]


def _parameters_tree(nb):
    """The parsed ``parameters`` cell; a ``ValueError`` naming the line where it is not valid Python."""
    import ast

    try:
        return ast.parse(parameters_cell(nb)["source"])
    except SyntaxError as exc:
        raise ValueError(f"the parameters cell is not valid Python (line {exc.lineno}: {exc.msg})") from None


def parameter_names(nb) -> set[str]:
    """Names assigned in the ``parameters`` cell."""
    import ast

    tree = _parameters_tree(nb)
    return {t.id for node in tree.body if isinstance(node, (ast.Assign, ast.AnnAssign))
            for t in (node.targets if isinstance(node, ast.Assign) else [node.target]) if isinstance(t, ast.Name)}


def parameter_defaults(nb) -> dict:
    """The literal default of each name assigned in the ``parameters`` cell (names whose value is
    not a Python literal are left out)."""
    import ast

    out = {}
    for node in _parameters_tree(nb).body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            try:
                out[node.targets[0].id] = ast.literal_eval(node.value)
            except ValueError:
                continue
    return out


def results_name(nb, parameters: dict, name: str = "notebook") -> str:
    """The name of the results file a run of ``nb`` writes into its output folder: the override
    ``parameters["results_json"]`` if given, else the default of the ``parameters`` cell.

    The default must be one plain string literal (``results_json = "NN_name.json"``) assigned once in
    the cell, so that the name is known before the kernel starts: an expression
    (``"../" + "x.json"``), a name assigned twice or by unpacking is refused.  Either way the name must
    be a plain file name ending in ``.json`` (:func:`~repswitch.io.output.check_file_name`).

    Raises
    ------
    ValueError
        Naming ``name`` (the notebook) and the parameter ``results_json``.
    """
    import ast

    option = f"parameter results_json of {name}"
    if "results_json" in parameters:
        return check_file_name(parameters["results_json"], option, ".json")
    tree = _parameters_tree(nb)
    binds = [node for node in ast.walk(tree) if isinstance(node, ast.Name) and node.id == "results_json"
             and isinstance(node.ctx, ast.Store)]
    if not binds:
        raise ValueError(f"{name}: the parameters cell does not define results_json")
    plain = [node for node in tree.body if isinstance(node, ast.Assign) and len(node.targets) == 1
             and isinstance(node.targets[0], ast.Name) and node.targets[0].id == "results_json"]
    if len(binds) > 1 or len(plain) != 1:
        raise ValueError(f"{option}: the parameters cell must assign it once, as results_json = \"NN_name.json\", "
                         f"got {len(binds)} assignment(s)")
    value = plain[0].value
    if not (isinstance(value, ast.Constant) and isinstance(value.value, str)):
        raise ValueError(f"{option}: its default must be a plain string literal (a file name, e.g. "
                         f"\"{name}.json\"), got the expression {ast.unparse(value)}")
    return check_file_name(value.value, option, ".json")


def results_path(nb, parameters: dict, out_dir: Path, name: str = "notebook") -> Path:
    """``out_dir / results_name(...)``, refused unless it stays inside ``out_dir`` (not a link out of it)."""
    out_dir = Path(out_dir).resolve()
    path = out_dir / results_name(nb, parameters, name)
    if path.resolve().parent != out_dir:
        raise ValueError(f"parameter results_json of {name}: {path} leads out of the output folder {out_dir} "
                         f"(to {path.resolve()}); remove it or choose another name")
    return path


def _kind(value) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, (int, float)):
        return "number"
    if isinstance(value, (list, tuple)):
        return "list"
    if isinstance(value, dict):
        return "mapping"
    if value is None:
        return "none"
    return "string"


def check_parameters(nb, parameters: dict, name: str = "notebook") -> None:
    """Refuse overrides the notebook cannot take: a name its ``parameters`` cell does not assign
    (papermill would inject it and the run would ignore it), or a value of another kind than the
    default (a number where the default is a list, ...; ``None`` defaults accept anything, and an
    integer default wants an integer).  Raises ``ValueError`` naming the parameter."""
    try:
        names = parameter_names(nb)
    except ValueError as exc:
        raise ValueError(f"{name}: {exc}") from None
    unknown = sorted(set(parameters) - names)
    if unknown:
        raise ValueError(f"{name} has no parameter {', '.join(map(repr, unknown))}; its parameters are "
                         f"{', '.join(sorted(names))}")
    defaults = parameter_defaults(nb)
    for key, value in parameters.items():
        if key not in defaults or defaults[key] is None:
            continue
        want, got = _kind(defaults[key]), _kind(value)
        if want != got:
            hint = f"; write -p '{key}=[{value}]'" if want == "list" and got != "list" else ""
            raise ValueError(f"parameter {key} of {name} must be a {want} like its default "
                             f"{defaults[key]!r}, got {value!r}{hint}")
        if (isinstance(defaults[key], int) and not isinstance(defaults[key], bool)
                and not float(value).is_integer()):
            raise ValueError(f"parameter {key} of {name} must be an integer (default {defaults[key]!r}), "
                             f"got {value!r}")
    if "results_json" in parameters:   # the default's own checks: results_name, before any kernel starts
        results_name(nb, parameters, name)


def _cells(nb) -> list[tuple[str, str, tuple]]:
    return [(c["cell_type"], c["source"].strip(), tuple(c.get("metadata", {}).get("tags", []))) for c in nb.cells]


def check_notebook(md: Path | str, ipynb: Path | str | None = None) -> list[str]:
    """Problems with a notebook and its ``.ipynb`` twin (an empty list when all is well).

    Checks: exactly one cell tagged ``parameters``, defining ``results_json``, every line of
    which papermill can read (``papermill --help-notebook``, overrides); fast parameters
    that are all defined in that cell; the jupytext round trip ``.md -> .ipynb -> .md``
    keeps every cell and the fast parameters; and, when ``ipynb`` exists (default: the
    paired file next to ``md``), its cells and fast parameters equal those of the ``.md``.
    """
    import jupytext
    import nbformat

    md = Path(md)
    problems = []
    nb = read_notebook(md)
    try:
        names = parameter_names(nb)
    except ValueError as exc:
        return [f"{md.name}: {exc}"]
    try:
        results_name(nb, {}, md.name)
    except ValueError as exc:
        problems.append(str(exc))
    import logging

    from papermill.translators import PythonTranslator

    logging.getLogger("papermill").setLevel(logging.ERROR)
    seen = {p.name for p in PythonTranslator.inspect(parameters_cell(nb))}
    if names - seen:  # e.g. a '=' in a comment: papermill then calls the parameter unknown
        problems.append(f"{md.name}: papermill cannot read the parameter line(s) of {sorted(names - seen)} "
                        "(keep one 'name = value  # comment' per line, no '=' in the comment)")
    extra = set(fast_parameters(nb)) - names
    if extra:
        problems.append(f"{md.name}: fast parameters {sorted(extra)} are not defined in the parameters cell")
    else:
        try:
            check_parameters(nb, fast_parameters(nb), md.name)
        except ValueError as exc:
            problems.append(f"fast parameters: {exc}")
    from jupytext.config import JupytextConfiguration, load_jupytext_config

    # jupytext.toml (the notebook folder's or its parent's: the repository's) keeps the fast
    # parameters; a notebook elsewhere gets the same filter (metadata "repswitch" kept)
    config = (load_jupytext_config(str(md.parent)) or load_jupytext_config(str(md.resolve().parent.parent))
              or JupytextConfiguration(notebook_metadata_filter="repswitch"))
    twin = nbformat.reads(jupytext.writes(nb, fmt="ipynb"), as_version=4)
    back = jupytext.reads(jupytext.writes(twin, fmt="md:myst", config=config), fmt="md:myst")
    if _cells(back) != _cells(nb) or fast_parameters(back) != fast_parameters(nb):
        problems.append(f"{md.name}: the jupytext round trip .md -> .ipynb -> .md changes the notebook")
    ipynb = Path(ipynb) if ipynb is not None else md.with_suffix(".ipynb")
    if ipynb.exists():
        other = nbformat.read(ipynb, as_version=4)
        if _cells(other) != _cells(nb):
            diff = next((i for i, (a, b) in enumerate(zip(_cells(other), _cells(nb))) if a != b),
                        min(len(other.cells), len(nb.cells)))
            problems.append(f"{md.name} and {ipynb.name} disagree (first differing cell: {diff}); "
                            f"regenerate with `jupytext --to ipynb {md}` or sync the .md")
        elif fast_parameters(other) != fast_parameters(nb):
            problems.append(f"{md.name} and {ipynb.name} have different fast parameters")
    return problems


def to_ipynb(md: Path | str, ipynb: Path | str | None = None) -> Path:
    """Write the ``.ipynb`` twin of ``md`` (default: next to it, as the pairing does)."""
    import jupytext

    md = Path(md)
    ipynb = Path(ipynb) if ipynb is not None else md.with_suffix(".ipynb")
    nb = read_notebook(md)
    parameters_cell(nb)
    jupytext.write(nb, ipynb, fmt="ipynb")
    return ipynb


def execute(md: Path | str, out_dir: Path | str, parameters: dict | None = None, fast: bool = False,
            kernel_name: str = "python3") -> dict:
    """Execute one notebook into ``out_dir`` (also its working directory).

    Returns a record ``{"notebook", "seconds", "mode", "parameters", "ok", "error"}``.
    """
    import logging

    import papermill

    # papermill's type inference of the parameters cell warns about every commented line
    logging.getLogger("papermill").setLevel(logging.ERROR)
    # one BLAS thread per kernel: the matrices are small (a few hundred states) and a threaded
    # OpenBLAS on a busy 2-core machine is up to 100x slower (eigvals of 260 x 260: 1.7 s vs 15 ms)
    for var in BLAS_THREAD_VARS:
        os.environ.setdefault(var, "1")
    md = Path(md).resolve()
    out_dir = Path(check_output_dir(out_dir, "out_dir", forbidden=[md.parent])).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    nb = read_notebook(md)
    params = fast_parameters(nb) if fast else {}
    params.update(parameters or {})
    check_parameters(nb, params, md.stem)
    # a run that fails must not leave the previous run's results behind for the report to read;
    # the results file is a plain file name inside out_dir (results_path), so only files of out_dir go
    for stale in (results_path(nb, params, out_dir, md.stem), out_dir / f"{md.stem}.ipynb"):
        if stale.is_file():
            stale.unlink()
    t0 = time.perf_counter()
    error = None
    with tempfile.TemporaryDirectory(prefix="repswitch-nb-") as tmp:
        # papermill's input: a fresh .ipynb from the .md (the paired copy in notebooks/ is left alone)
        ipynb = to_ipynb(md, Path(tmp) / f"{md.stem}.ipynb")
        try:
            papermill.execute_notebook(str(ipynb), str(out_dir / ipynb.name), parameters=params,
                                       cwd=str(out_dir), kernel_name=kernel_name, progress_bar=False,
                                       log_output=False)
        except Exception as exc:  # papermill raises PapermillExecutionError on a cell error
            lines = str(exc).strip().splitlines()
            error = f"{type(exc).__name__}: {lines[-1] if lines else ''}"
    seconds = time.perf_counter() - t0
    return {"notebook": md.stem, "seconds": round(seconds, 2), "mode": "fast" if fast else "full",
            "parameters": params, "ok": error is None, "error": error}


def run_all(names, out_dir: Path | str, directory: Path | str, fast: bool = False,
            parameters: dict | None = None, stream=sys.stdout, jobs: int = 1) -> list[dict]:
    """Execute the notebooks of ``directory`` (all, or those named) into ``out_dir`` and record
    ``timings.json`` there.

    ``jobs > 1`` runs that many notebooks at a time (one kernel each); the wall time of
    each notebook is then measured while others run.
    """
    paths = notebook_paths(directory)
    check_output_dir(out_dir, "--out", forbidden=[directory])   # never the notebooks (their paired .ipynb)
    if names:
        wanted = {n.removesuffix(".md") for n in names}
        unknown = wanted - {p.stem for p in paths}
        if unknown:
            raise ValueError(f"no such notebook(s) {sorted(unknown)}; present: {[p.stem for p in paths]}")
        paths = [p for p in paths if p.stem in wanted]
    for p in paths:  # every override and results name checked before the first kernel starts
        nb = read_notebook(p)
        params = {**(fast_parameters(nb) if fast else {}), **(parameters or {})}
        check_parameters(nb, params, p.stem)
        results_path(nb, params, out_dir, p.stem)
    out_dir = Path(out_dir).resolve()
    timings_path = out_dir / TIMINGS
    old = {}
    if names and timings_path.is_file():   # a partial run keeps the other notebooks' previous records
        try:
            old = json.loads(timings_path.read_text(encoding="utf-8-sig"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"{timings_path}: not valid JSON ({exc}); delete it or run every notebook") from None
        if not isinstance(old, dict) or not isinstance(old.get("notebooks", []), list):
            raise ValueError(f"{timings_path}: not a timings file (a JSON object with a list 'notebooks'); "
                             "delete it or run every notebook")
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    def show(rec):
        flag = "ok" if rec["ok"] else f"FAILED ({rec['error']})"
        print(f"{rec['notebook']:<32s} {rec['seconds']:7.2f} s  [{rec['mode']}] {flag}", file=stream, flush=True)
        return rec

    if jobs > 1 and len(paths) > 1:
        # worker processes, not threads: papermill changes the working directory (process-wide)
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        order = sorted(paths, key=lambda p: -expected_seconds(read_notebook(p)))   # longest first
        with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(execute, p, out_dir, parameters, fast) for p in order]
            done = {id(f): show(f.result()) for f in as_completed(futures)}
        records = sorted((done[id(f)] for f in futures), key=lambda r: r["notebook"])
    else:
        records = [show(execute(p, out_dir, parameters=parameters, fast=fast)) for p in paths]
    total = time.perf_counter() - t0
    print(f"{'all notebooks':<32s} {total:7.2f} s", file=stream, flush=True)
    by_name = {r["notebook"]: r for r in old.get("notebooks", []) if isinstance(r, dict) and "notebook" in r}
    by_name.update({r["notebook"]: r for r in records})
    timings = {"notebooks": [by_name[k] for k in sorted(by_name)], "total_seconds": round(total, 2), "jobs": jobs,
               "mode": "fast" if fast else "full", "cpu_count": os.cpu_count(),
               "blas_threads": {v: os.environ.get(v, "1") for v in BLAS_THREAD_VARS},
               "finished": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())}
    write_json(timings_path, timings)
    return records


def parse_assignments(items) -> dict:
    """``["N=100", "deltas=[0.2]"]`` -> ``{"N": 100, "deltas": [0.2]}`` (values read as YAML)."""
    import yaml

    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.isidentifier():
            raise ValueError(f"parameter must be KEY=VALUE with KEY a Python name, got {item!r}")
        try:
            out[key] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            where = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise ValueError(f"parameter {key}: {value!r} is not a YAML value ({where}); "
                             f"quote lists and strings, e.g. -p '{key}=[0.2, 0.3]'") from None
    return out
