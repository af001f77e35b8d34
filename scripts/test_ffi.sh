#!/usr/bin/env bash
# The C ABI's checks (docs/ffi.md), run by scripts/test_all.sh:
#
#   bash scripts/test_ffi.sh            # check
#   bash scripts/test_ffi.sh --update   # regenerate include/quadrs.h, then check
#
# 1. cbindgen (installed with `cargo install --locked cbindgen` when missing);
# 2. builds libquadrs.a / libquadrs.so (release) and the Rust reference loops;
# 3. regenerates the header into a temporary file: fails when include/quadrs.h is stale;
# 4. compiles the header as C11 and as C++17 with -Wall -Wextra -Werror (a PX4 module is C++);
# 5. builds examples/c with `cc -Wall -Werror` against libquadrs.a, runs them, and compares
#    their command logs byte for byte with the same loops in Rust
#    (crates/quad-ffi/examples/reference_log.rs); runs figure8 linked to libquadrs.so too;
# 6. valgrind memcheck on both examples: no error, no leak (--error-exitcode);
# 7. quad-dyn as #![no_std]: cargo build -p quad-dyn --no-default-features (and + alloc).
# Needs: cargo, cc, g++, make, valgrind, cmp.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
LIB=$TARGET/release
BUILD=$TARGET/c-examples
start=$(date +%s)
step() { printf '\n==> [%ss] %s\n' "$(( $(date +%s) - start ))" "$*"; }
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

step "cbindgen"
if ! command -v cbindgen >/dev/null 2>&1; then
    t0=$(date +%s)
    cargo install --locked cbindgen
    echo "cbindgen installed in $(( $(date +%s) - t0 )) s"
fi
cbindgen --version

step "cargo build --release -p quad-ffi (libquadrs.a, libquadrs.so, reference loops)"
cargo build --release -p quad-ffi --lib --example reference_log
ls -l "$LIB/libquadrs.a" "$LIB/libquadrs.so"

step "header: include/quadrs.h up to date"
cbindgen --quiet --config crates/quad-ffi/cbindgen.toml --crate quad-ffi --output "$TMP/quadrs.h"
if [ "${1:-}" = "--update" ]; then
    cp "$TMP/quadrs.h" include/quadrs.h
    echo "include/quadrs.h regenerated"
fi
if ! diff -u include/quadrs.h "$TMP/quadrs.h"; then
    echo "error: include/quadrs.h is stale; regenerate it with: bash scripts/test_ffi.sh --update" >&2
    exit 1
fi

step "header compiles as C11 and C++17 with -Wall -Wextra -Werror"
printf '#include "quadrs.h"\nint main(void) { return quadrs_abi_version() == QUADRS_ABI_VERSION ? 0 : 1; }\n' > "$TMP/h.c"
cc -std=c11 -Wall -Wextra -Werror -pedantic -Iinclude -fsyntax-only "$TMP/h.c"
g++ -std=c++17 -Wall -Wextra -Werror -Iinclude -fsyntax-only -x c++ "$TMP/h.c"

step "C examples: build against libquadrs.a"
make -s -C examples/c ROOT="$ROOT" LIBDIR="$LIB" BUILD="$BUILD" CC=cc
# the shared library as well
cc -std=c11 -D_POSIX_C_SOURCE=200809L -O2 -Wall -Wextra -Werror -ffp-contract=off -Iinclude \
    examples/c/figure8.c -L"$LIB" -lquadrs -lm -Wl,-rpath,"$LIB" -o "$BUILD/figure8_shared"

step "C loops equal the Rust loops bit for bit"
REF=$LIB/examples/reference_log
for ex in figure8 hover; do
    "$BUILD/$ex" > "$TMP/$ex.c.log"
    "$REF" "$ex" > "$TMP/$ex.rust.log"
    if ! cmp "$TMP/$ex.c.log" "$TMP/$ex.rust.log"; then
        diff "$TMP/$ex.c.log" "$TMP/$ex.rust.log" | head -5 >&2
        echo "error: $ex: the C loop's commands differ from the Rust loop's" >&2
        exit 1
    fi
    echo "$ex: $(wc -l < "$TMP/$ex.c.log") log lines identical"
done
"$BUILD/figure8_shared" 200 > "$TMP/shared.log"
head -n 200 "$TMP/figure8.rust.log" | cmp - "$TMP/shared.log"
echo "figure8 linked to libquadrs.so: identical"

step "valgrind memcheck: no error, no leak"
for run in "figure8 100" "hover 50"; do
    set -- $run
    valgrind --quiet --tool=memcheck --error-exitcode=99 --leak-check=full \
        --errors-for-leak-kinds=definite,indirect,possible "$BUILD/$1" "$2" > /dev/null
    echo "$1 ($2 steps): clean"
done

step "quad-dyn as #![no_std]"
cargo build -p quad-dyn --no-default-features
cargo build -p quad-dyn --no-default-features --features alloc

step "done: the C ABI checks passed"
