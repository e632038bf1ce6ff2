#!/usr/bin/env bash
# Builds the ftfof Python package into a local virtual environment and runs its checks: the
# pytest suite, the end-to-end example and the overhead benchmark. Needs only python3 (>= 3.9,
# with venv) and cargo; everything else (maturin, numpy, pytest, pymoo, matplotlib) comes
# from PyPI into the venv, so a fresh clone needs nothing installed by hand.
#
#   crates/ftfof-py/test.sh            # what .ci/run and the README's test command run
#   FTFOF_PY_VENV=DIR PYTHON=python3.12 crates/ftfof-py/test.sh
#
# The venv lives in target/ (git-ignored) and is reused; the extension is a release build
# (`maturin develop --release`), as `pip install ./crates/ftfof-py` makes it.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="${FTFOF_PY_VENV:-$root/target/python-venv}"
python="${PYTHON:-python3}"

command -v "$python" >/dev/null || { echo "missing $python (Python >= 3.9 with the venv module)"; exit 1; }
if [ ! -x "$venv/bin/python" ]; then
  echo "== creating the virtual environment $venv"
  "$python" -m venv "$venv"
fi
export VIRTUAL_ENV="$venv"
export PATH="$venv/bin:$PATH"
echo "== pip install maturin numpy pytest pymoo matplotlib (into $venv)"
python -m pip install --quiet --disable-pip-version-check --upgrade pip
python -m pip install --quiet --disable-pip-version-check \
  "maturin>=1.9,<2" "numpy>=1.21,<3" "pytest>=7,<10" "pymoo>=0.6.1,<0.7" "matplotlib>=3.5,<4"
python --version

cd "$here"
echo "== maturin develop --release"
start=$(date +%s)
nice -n "${FTFOF_NICE:-0}" maturin develop --release --quiet
echo "   built in $(( $(date +%s) - start )) s"

echo "== pytest crates/ftfof-py/tests"
python -m pytest tests -q -p no:cacheprovider

echo "== examples/end_to_end.py --quick"
python examples/end_to_end.py "$root/target/python-example" --quick

echo "== bench/overhead.py"
python bench/overhead.py --reps 20
grep -m1 'model name' /proc/cpuinfo 2>/dev/null || true
