#!/usr/bin/env python3
"""Compare criterion medians with the budgets in benches/budgets.toml.

Reads target/criterion/<group>/<id>/new/estimates.json (criterion replaces '/' and a few
other characters of group names by '_' in directory names), prints a table and exits 1 if
any median exceeds its budget or a budgeted benchmark has no estimate.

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
        group, bid, limit = b["group"], str(b["id"]), float(b["median_ms"])
        est = args.criterion / safe(group) / safe(bid) / "new" / "estimates.json"
        if not est.is_file():
            rows.append((group, bid, None, limit, "MISSING"))
            failed = True
            continue
        with open(est) as f:
            median_ms = json.load(f)["median"]["point_estimate"] / 1e6
        ok = median_ms <= limit
        failed |= not ok
        rows.append((group, bid, median_ms, limit, "ok" if ok else "OVER"))
    print(f"{'group':<12} {'id':>6} {'median ms':>10} {'budget ms':>10}  status")
    for group, bid, med, limit, status in rows:
        med_s = f"{med:10.3f}" if med is not None else f"{'-':>10}"
        print(f"{group:<12} {bid:>6} {med_s} {limit:10.3f}  {status}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
