#!/usr/bin/python3
"""Summaries of `graspose eval` instances.csv files beyond the report's means.

    bench/ape_heldout_stats.py eval/drill/instances.csv [more.csv ...]

Per file: instances, 5cm/5deg rate, median and mean position error (cm) and orientation
error (deg), the share under 5 deg and under 5 cm, and the share of flips (orientation error
over 90 deg: the object read backwards). Standard library only.
"""
import csv
import statistics
import sys


def summarise(path):
    rows = list(csv.DictReader(open(path, newline="")))
    matched = [r for r in rows if r["matched"] == "1"]
    if not matched:
        return f"{path}: no matched instances"
    position = [100.0 * float(r["position_error_m"]) for r in matched]
    rotation = [float(r["orientation_error_deg"]) for r in matched]
    ok = sum(int(r["ok_5cm5deg"]) for r in rows) / len(rows)
    share = lambda values, test: 100.0 * sum(test(v) for v in values) / len(values)
    return (f"{path}: n {len(rows)}, 5cm5deg {100 * ok:.1f}%, position median "
            f"{statistics.median(position):.2f} mean {statistics.mean(position):.2f} cm, "
            f"rotation median {statistics.median(rotation):.1f} mean {statistics.mean(rotation):.1f} "
            f"deg, <5 deg {share(rotation, lambda v: v < 5):.0f}%, <5 cm "
            f"{share(position, lambda v: v < 5):.0f}%, flips >90 deg {share(rotation, lambda v: v > 90):.0f}%")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for name in sys.argv[1:]:
        print(summarise(name))
