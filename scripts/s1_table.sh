#!/usr/bin/env bash
# Run scenario S1 with every controller through the figure-8 example and print the
# lines the README's results table is made from.
#
#   bash scripts/s1_table.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --example figure8 --quiet
run() {
    echo "### figure8 $*"
    ./target/release/examples/figure8 "$@" | grep -E 'MSE|max error|max \|vz\||wind estimate|compute time|fallbacks|MPC paths|over 20 ms'
}
run --ctrl lqr
run --ctrl mpc --horizon 50 --no-state-constraints
run --ctrl mpc --horizon 50
run --ctrl ndi
run --ctrl andi
run --ctrl mpc --horizon 200
run --ctrl mpc --horizon 50 --no-fast-path
