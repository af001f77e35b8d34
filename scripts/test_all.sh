#!/usr/bin/env bash
# The one test command of quadrs (README, .ci/run): every Rust and Python test.
#
#   bash scripts/test_all.sh
#
# 1. creates its own virtualenv (.venv, or $QUADRS_VENV) and installs the test tools
#    from PyPI (maturin, numpy, pytest, matplotlib, mypy for stubtest, hypothesis for
#    the fuzz of the public surface, dask[distributed] and tqdm for the sweep tests);
# 2. builds and installs the Python module exactly as a user does,
#    `pip install ./crates/quad-py` (maturin backend, release build);
# 3. runs `cargo test --workspace` (all members, quad-py included);
# 4. runs pytest (python_tests/, against the installed module);
# 5. runs scripts/test_ffi.sh (the C ABI from C and C++, valgrind, quad-dyn no_std).
# Exits non-zero on any failure, and also when a step ran no tests at all.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
VENV=${QUADRS_VENV:-$ROOT/.venv}
PYTHON=${PYTHON:-python3}
start=$(date +%s)
step() { printf '\n==> [%ss] %s\n' "$(( $(date +%s) - start ))" "$*"; }

step "virtualenv $VENV"
if [ ! -x "$VENV/bin/python" ]; then
    "$PYTHON" -m venv "$VENV"
fi
VPY=$VENV/bin/python
"$VPY" -m pip install --quiet "maturin>=1.9.4,<2" numpy pytest matplotlib mypy hypothesis \
    "dask[distributed]" tqdm

step "build + install the module: pip install ./crates/quad-py"
# An in-tree extension left by `maturin develop` would shadow the fresh build.
rm -f crates/quad-py/python/quadrs/_quadrs*.so crates/quad-py/python/quadrs/_quadrs*.pyd
"$VPY" -m pip install --quiet --force-reinstall --no-deps ./crates/quad-py
"$VPY" -c "import quadrs, sys; print('quadrs', quadrs.__version__, 'from', quadrs.__file__)"

step "cargo test --workspace"
# quad-py's test binary is linked by pyo3 against this interpreter's libpython:
# pin the interpreter and make its shared library findable at run time.
export PYO3_PYTHON=$VPY
LIBDIR=$("$VPY" -c 'import sysconfig; print(sysconfig.get_config_var("LIBDIR") or "")')
export LD_LIBRARY_PATH="${LIBDIR}${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
cargo_log=$(mktemp)
trap 'rm -f "$cargo_log"' EXIT
# --no-fail-fast: report every failing crate; keep going to pytest, fail at the end.
rust_rc=0
cargo test --workspace --no-fail-fast 2>&1 | tee "$cargo_log" || rust_rc=$?
rust_passed=$(awk '/^test result: ok\./ { for (i = 1; i < NF; i++) if ($(i + 1) ~ /^passed/) s += $i } END { print s + 0 }' "$cargo_log")
if [ "${rust_passed:-0}" -eq 0 ]; then
    echo "error: cargo test ran no tests" >&2
    rust_rc=1
fi

step "pytest"
# Run from the repository root so that pytest.ini applies; quadrs is imported from
# the virtualenv (python_tests/ never puts the source tree on sys.path).
py_log=$(mktemp)
trap 'rm -f "$cargo_log" "$py_log"' EXIT
py_rc=0
"$VPY" -m pytest 2>&1 | tee "$py_log" || py_rc=$?
py_passed=$(grep -Eo '[0-9]+ passed' "$py_log" | tail -1 | grep -Eo '[0-9]+' || echo 0)
if [ "${py_passed:-0}" -eq 0 ]; then
    echo "error: pytest ran no tests" >&2
    py_rc=1
fi

step "the C ABI: scripts/test_ffi.sh (header staleness, C/C++ builds, bit-for-bit loops, valgrind, no_std)"
ffi_rc=0
bash scripts/test_ffi.sh || ffi_rc=$?

if [ "$rust_rc" -ne 0 ] || [ "$py_rc" -ne 0 ] || [ "$ffi_rc" -ne 0 ]; then
    step "FAILED: cargo test exit $rust_rc ($rust_passed passed), pytest exit $py_rc ($py_passed passed), test_ffi.sh exit $ffi_rc"
    grep -E '^(test .* FAILED|FAILED |ERROR )' "$cargo_log" "$py_log" >&2 || true
    exit 1
fi
step "done: $rust_passed Rust tests and $py_passed Python tests passed"
