"""The recordings of the emulated Fig. 13 experiments (:mod:`repswitch.testbed.fig13`): ``repswitch
record-traces`` reproduces the traces of ``data/`` bit for bit."""
import filecmp

from repswitch.cli import main
from repswitch.io.paths import data_dir


def test_record_traces_reproduces_data_bit_for_bit(tmp_path):
    assert main(["record-traces", "--out", str(tmp_path)]) == 0
    regenerated = (tmp_path / "MANIFEST").read_text().splitlines()
    names = [line.split()[1] for line in regenerated]
    assert len(names) == 10                                   # 5 traces, CSV + JSON each
    match, mismatch, errors = filecmp.cmpfiles(data_dir(), tmp_path, names, shallow=False)
    assert mismatch == [] and errors == [] and len(match) == len(names)
    # data/MANIFEST lists the same digests for these files (and also the real recordings)
    listed = set((data_dir() / "MANIFEST").read_text().splitlines())
    assert set(regenerated) <= listed
