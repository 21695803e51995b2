"""The block diagrams of the paper's schemes (``repswitch.plotting.diagrams``)."""
from __future__ import annotations

import xml.etree.ElementTree as ET
import pytest

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

from repswitch.plotting import diagrams  # noqa: E402


def test_each_diagram_names_the_signals_of_its_figure():
    expected = {"Fig. 1": {"$R$", "$E$", "$U$", "$Y$", "$Y_d$"},
                "Fig. 3": {"$R$", "$E_{ref}$", "$U_{ref}$", "$Y_{th}$", "$U_r$", "$E$", "$Y_d$"},
                "Fig. 4": {"$Y_{th}$", "$U_c$", r"$\hat Y$", "$E_r$", "$U_r$", "$Y_d$"},
                "Fig. 6": {"$U_{rl}$", r"$|S| > \sigma$", "$Q z^{-N}$", r"$\hat P^{-1} Q z^{-N}$", "$E_r$"},
                "Fig. 7": {r"$\hat J^{+}$", r"$L_c J_q$", "$z^{-3}$", r"$\dot F$", "$U$", "$Y$"}}
    assert set(diagrams.DIAGRAMS) == set(expected)
    for paper, draw in diagrams.DIAGRAMS.items():
        d = draw()
        assert expected[paper] <= set(d.labels()), paper
        assert d.fig.get_size_inches()[0] == 7.0
        plt.close(d.fig)


def test_junction_ports_are_on_the_circle():
    d = diagrams.Diagram(2.0, 1.0)
    d.junction("s", 1.0, 0.5)
    assert d.port("s", "l") == (1.0 - diagrams.RADIUS, 0.5)
    assert d.port("s", "t") == (1.0, 0.5 + diagrams.RADIUS)
    d.block("b", 0.5, 0.5, "$P$", w=0.6, h=0.4)
    assert d.port("b", "r") == (0.8, 0.5) and d.port("b", "b") == (0.5, 0.3)
    plt.close(d.fig)


@pytest.mark.slow
def test_svgs_are_written_once_and_identical_on_a_rebuild(tmp_path):
    paths = diagrams.write_svgs(tmp_path)
    assert [p.name for p in paths] == ["fig1.svg", "fig3.svg", "fig4.svg", "fig6.svg", "fig7.svg"]
    first = [p.read_bytes() for p in paths]
    for p in paths:
        assert ET.fromstring(p.read_bytes()).tag.endswith("svg")
    diagrams.write_svgs(tmp_path)
    assert [p.read_bytes() for p in paths] == first
    assert not list(tmp_path.glob("*.tmp"))
