#!/usr/bin/env python3
"""Compare criterion medians with the budgets in benches/budgets.toml.

Reads target/criterion/<group>/<id>/new/estimates.json (criterion replaces '/' and a few
other characters of group names by '_' in directory names), or, for budgets with
`metric = "per_state_median"` or `"per_state_worst"`, the per-state distribution the MPC
bench writes next to it (per_state.json: the median, or the slowest state, over the
recorded states of one timed pass). The limit is `median_ms` (or `limit_ms`). Prints a
table and exits 1 if any figure exceeds its budget or a budgeted benchmark has no
estimate.

    python3 scripts/check_budgets.py [--budgets benches/budgets.toml] [--criterion target/criterion]
"""

import argparse
import json
import sys
import tomllib
from pathlib import Path

UNSAFE = '?"/\\*<>:|^'


def safe(name: str) -> str:
    return "".join("_" if c in UNSAFE else c for c in name)


def main() -> int:
    root = Path(__file__).resolve().parent.parent
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budgets", type=Path, default=root / "benches" / "budgets.toml")
    ap.add_argument("--criterion", type=Path, default=root / "target" / "criterion")
    args = ap.parse_args()
    with open(args.budgets, "rb") as f:
        budgets = tomllib.load(f).get("budget", [])
    if not budgets:
        print(f"no [[budget]] entries in {args.budgets}", file=sys.stderr)
        return 1
    rows, failed = [], False
    for b in budgets:
        group, bid = b["group"], str(b["id"])
        limit = float(b["limit_ms"] if "limit_ms" in b else b["median_ms"])
        metric = b.get("metric", "criterion_median")
        per_state = metric in ("per_state_median", "per_state_worst")
        base = args.criterion / safe(group) / safe(bid)
        est = base / "per_state.json" if per_state else base / "new" / "estimates.json"
        if not est.is_file():
            rows.append((group, bid, metric, None, limit, "MISSING"))
            failed = True
            continue
        with open(est) as f:
            data = json.load(f)
        if metric == "per_state_median":
            median_ms = float(data["per_state_median_ms"])
        elif metric == "per_state_worst":
            median_ms = float(data["per_state_worst_ms"])
        else:
            median_ms = data["median"]["point_estimate"] / 1e6
        ok = median_ms <= limit
        failed |= not ok
        rows.append((group, bid, metric, median_ms, limit, "ok" if ok else "OVER"))
    print(f"{'group':<14} {'id':>6} {'metric':<17} {'value ms':>10} {'budget ms':>10}  status")
    for group, bid, metric, med, limit, status in rows:
        med_s = f"{med:10.4f}" if med is not None else f"{'-':>10}"
        print(f"{group:<14} {bid:>6} {metric:<17} {med_s} {limit:10.4f}  {status}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
