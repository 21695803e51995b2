"""``repswitch lmi-map --jacobian rotation --rotation-test``: the multiplier test of the complex-gain channel by
default under the common law, its rows those of the Python API; a test that does not apply is refused in one line
(exit 2, nothing written)."""
import json

import numpy as np
import pytest

from repswitch.cli import main
from repswitch.design import ControllerDesign
from repswitch.jacobian.certificate import JacobianQuadraticTest, certified_rotation
from repswitch.jacobian.complexgain import destabilising_rotation


@pytest.mark.slow
def test_the_default_rotation_test_is_the_multiplier_one(tmp_path, capsys):
    out = tmp_path / "rotation.json"
    assert main(["lmi-map", "--jacobian", "rotation", "--N", "7", "--gains", "4", "--gain-at", "input",
                 "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["backend"] == "multiplier" and data["certified"] is True
    (row,) = data["gains"]["input"]
    assert row["test"] == "multiplier" and row["certificate"]["verdict"] == "certified"
    design = ControllerDesign.paper(7, 4.0)
    search = certified_rotation(JacobianQuadraticTest(design, "common", "input", 0.01, test="multiplier"), 1.0, 0.1)
    assert row["theta_max_deg"] == pytest.approx(np.degrees(search.theta_max), abs=1e-12)
    bound = destabilising_rotation(design, gain_at="input").theta_unstable_deg
    assert bound - 5.0 < row["theta_max_deg"] < bound == pytest.approx(row["theta_unstable_deg"], abs=1e-9)
    assert row["certificate"]["rechecked_margin"] >= data["margin"]


@pytest.mark.parametrize("argv, words", [
    (["--jacobian", "rotation", "--law", "per-axis", "--rotation-test", "multiplier"],
     ["--rotation-test multiplier applies to --law common", "--rotation-test first-order"]),
    (["--rotation-test", "first-order"], ["--rotation-test applies only to --jacobian rotation"]),
    (["--jacobian", "rotation", "--rotation-test", "kyp"], ["--rotation-test", "invalid choice"]),
])
def test_a_rotation_test_that_does_not_apply_is_refused(tmp_path, capsys, argv, words):
    out = tmp_path / "m.json"
    with pytest.raises(SystemExit) as exc:
        main(["lmi-map", "--N", "7", "--gains", "4", *argv, "--json", str(out)])
    _, err = capsys.readouterr()
    assert exc.value.code == 2 and "Traceback" not in err
    assert all(w in err for w in words), err
    assert list(tmp_path.iterdir()) == []
