#!/usr/bin/env bash
# The package as a user gets it (`make install-check`, run by .ci/run): `pip install .` (not
# editable, with the book extra) into a fresh virtual environment, then, from an empty folder
# outside the repository, import repswitch, ask every sub-command for its help, and run each
# command once on explicit paths (the data and notebooks of this repository).
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
start=$(date +%s)
${PYTHON:-python3} -m venv "$work/venv"
"$work/venv/bin/python" -m pip install --quiet --upgrade pip
"$work/venv/bin/python" -m pip install --quiet -c "$repo/constraints.txt" "$repo[book]"
cd "$work"
export OPENBLAS_NUM_THREADS=1
py="$work/venv/bin/python"
rs="$work/venv/bin/repswitch"
"$py" - <<'PY'
import pathlib, repswitch
where = pathlib.Path(repswitch.__file__).resolve()
assert "site-packages" in where.parts, f"repswitch imported from {where}, not from the installed copy"
print("install-check: repswitch", repswitch.__version__ if hasattr(repswitch, "__version__") else "", "from", where.parent)
PY
for cmd in "" lmi-map certify simulate record-traces replay book "book run" "book pages" "book build"; do
    $rs $cmd --help >/dev/null
done
# without the repository, data/ is not found: the message says how to give it
if $rs replay --trace open_loop_human.csv --out r.csv 2>err.txt; then echo "replay without a trace file succeeded" >&2; exit 1; fi
grep -q "file not found" err.txt
$rs simulate --scheme switching --out sim.csv >/dev/null
$rs replay --trace "$repo/data/open_loop_human.csv" --out rep.csv >/dev/null
$rs replay --trace "$repo/data/extmarker_201205101522-LAC-1-N-138-6.csv" --scheme predictive --out ext.csv >/dev/null
# REPSWITCH_DATA finds the shipped recordings: every ExtMarker file of data/ (its sidecar says so)
REPSWITCH_DATA="$repo/data" "$py" -c "
import pathlib, sys
from repswitch.io.recordings import recordings
found, shipped = [p.name for p in recordings()], sorted(p.name for p in pathlib.Path(sys.argv[1]).glob('extmarker_*.csv'))
assert found == shipped and found, (found, shipped)" "$repo/data"
$rs certify --N 7 --json cert.json >/dev/null
$rs lmi-map --N 7 --gains 4 --json map.json >/dev/null
$rs certify --design "$repo/examples/stage.toml" --json stage.json >/dev/null
$rs record-traces --out traces >/dev/null
$rs book run 01_prc_derivation --fast --notebooks "$repo/notebooks" --out executed >/dev/null
$rs book pages --notebooks "$repo/notebooks" --out executed
test -s executed/report.md && test -s executed/01_prc_derivation.json
echo "install-check: every command ran from $work on the installed package ($(( $(date +%s) - start )) s)"
