"""The notebook runner's output policy (repswitch.book.runner): a results name is a plain file name
inside the output folder, the output folder is never the notebooks' folder, a parameters cell that
is not Python is a one-line error, and nothing outside the output folder is deleted or written."""
from __future__ import annotations

import pytest

from repswitch.book import runner as nbrun
from repswitch.cli import main

HEADER = """---
jupytext:
  text_representation:
    extension: .md
    format_name: myst
kernelspec:
  display_name: Python 3
  language: python
  name: python3
---
"""

TINY = HEADER + """
```{code-cell} ipython3
:tags: [parameters]

fail = False           # raise in the next cell
results_json = "98_tiny.json"
```

```{code-cell} ipython3
import json
assert not fail, "asked to fail"
json.dump({"notebook": "98_tiny", "claims": []}, open(results_json, "w"))
```
"""


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "nb").mkdir()
    (tmp_path / "nb" / "98_tiny.md").write_text(TINY, encoding="utf-8")
    (tmp_path / "victim.json").write_text("keep")
    return tmp_path


@pytest.mark.parametrize("name", ["../victim.json", "{abs}", "sub/x.json", "..", "x.txt", ".json", " x.json", ""])
def test_a_results_name_outside_the_output_folder_is_refused_before_anything_runs(folder, name):
    name = name.replace("{abs}", str(folder / "victim.json"))
    for fail in (True, False):
        with pytest.raises(ValueError, match="results_json"):
            nbrun.run_all(["98_tiny"], folder / "out", folder / "nb", parameters={"results_json": name, "fail": fail})
    assert (folder / "victim.json").read_text() == "keep" and not (folder / "out").exists()


def test_the_notebooks_folder_is_never_the_output(folder):
    (folder / "nb" / "98_tiny.ipynb").write_text("{}")
    with pytest.raises(ValueError, match="--out .*never writes into"):
        nbrun.run_all(["98_tiny"], folder / "nb", folder / "nb")
    with pytest.raises(ValueError, match="out_dir .*never writes into"):
        nbrun.execute(folder / "nb" / "98_tiny.md", folder / "nb")
    assert (folder / "nb" / "98_tiny.ipynb").read_text() == "{}"


def test_a_parameters_cell_that_is_not_python_is_one_line(folder, capsys):
    md = folder / "nb" / "98_tiny.md"
    md.write_text(TINY.replace("fail = False ", "fail = = False"), encoding="utf-8")
    with pytest.raises(ValueError, match=r"98_tiny: the parameters cell is not valid Python \(line 1"):
        nbrun.run_all(["98_tiny"], folder / "out", folder / "nb")
    with pytest.raises(SystemExit) as exc:
        main(["book", "run", "98_tiny", "--out", str(folder / "out"), "--notebooks", str(folder / "nb")])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert nbrun.check_notebook(md)[0].startswith("98_tiny.md: the parameters cell is not valid Python")


@pytest.mark.slow
def test_a_failed_run_removes_only_its_own_stale_results(folder):
    out = folder / "out"
    assert nbrun.execute(folder / "nb" / "98_tiny.md", out)["ok"]
    (out / "other.json").write_text("{}")
    failed = nbrun.execute(folder / "nb" / "98_tiny.md", out, parameters={"fail": True})
    assert not failed["ok"] and not (out / "98_tiny.json").exists()
    assert (out / "other.json").read_text() == "{}" and (folder / "victim.json").read_text() == "keep"


def test_a_corrupt_timings_file_is_named_before_any_kernel_starts(folder):
    (folder / "out").mkdir()
    (folder / "out" / nbrun.TIMINGS).write_text("[1, 2")
    with pytest.raises(ValueError, match="timings.json: not valid JSON"):
        nbrun.run_all(["98_tiny"], folder / "out", folder / "nb")
    assert not (folder / "out" / "98_tiny.ipynb").exists()


@pytest.mark.parametrize("default", ['"../" + "victim.json"', 'f"../victim.json"', "NAME",
                                     '"a.json"\nresults_json = "../victim.json"', 'name = "x.json"\nresults_json: str',
                                     "'98_tiny.json' if fail else '../victim.json'"])
def test_a_results_default_that_is_not_one_string_literal_is_refused_before_anything_runs(folder, capsys, default):
    md = folder / "nb" / "98_tiny.md"
    md.write_text(TINY.replace('results_json = "98_tiny.json"', "NAME = 'x'\nresults_json = " + default),
                  encoding="utf-8")
    with pytest.raises(ValueError, match="parameter results_json of 98_tiny|98_tiny: the parameters cell"):
        nbrun.run_all(["98_tiny"], folder / "out", folder / "nb")
    with pytest.raises(SystemExit) as exc:
        main(["book", "run", "--out", str(folder / "out"), "--notebooks", str(folder / "nb")])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.count("\n") == 1 and "98_tiny" in err and "results_json" in err, err
    assert any("results_json" in p for p in nbrun.check_notebook(md))
    assert (folder / "victim.json").read_text() == "keep" and not (folder / "out").exists()


def test_an_override_makes_a_non_literal_default_harmless(folder):
    md = folder / "nb" / "98_tiny.md"
    md.write_text(TINY.replace('results_json = "98_tiny.json"', 'results_json = "../" + "victim.json"'),
                  encoding="utf-8")
    assert nbrun.results_name(nbrun.read_notebook(md), {"results_json": "ok.json"}, "98_tiny") == "ok.json"


def test_a_results_file_that_links_out_of_the_output_folder_is_refused(folder):
    (folder / "out").mkdir()
    (folder / "out" / "98_tiny.json").symlink_to(folder / "victim.json")
    with pytest.raises(ValueError, match="results_json of 98_tiny: .* leads out of the output folder"):
        nbrun.run_all(["98_tiny"], folder / "out", folder / "nb")
    assert (folder / "victim.json").read_text() == "keep"
