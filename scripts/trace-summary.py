#!/usr/bin/env python3
"""Per-episode summary of `sensorbench eval --trace` files: when the camera first comes near
the expert view, whether and when it leaves again, and when the cheetah first flips, so that a
camera's departure can be set against the body's fall (results/README "main/").

    scripts/trace-summary.py TRACE.csv... > summary.csv

Columns: trace (file name), episode, steps, return (sum of rewards), first_near (first agent
step with view error < --near), median_error (median view error over agent steps 50-300; the whole
episode when it is shorter),
first_leave (first step after first_near with error > --leave; empty: never), first_flip (first
step with |torso pitch| = |proprio_1| > --flip rad; empty: never), final_error.
"""
import argparse
import csv
import os
import statistics
import sys


def first(values, test, start=0):
    return next((i for i in range(start, len(values)) if test(values[i])), None)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("traces", nargs="+")
    p.add_argument("--near", type=float, default=0.15)
    p.add_argument("--leave", type=float, default=0.3)
    p.add_argument("--flip", type=float, default=1.2)
    a = p.parse_args()
    table = [["trace", "episode", "steps", "return", "first_near", "median_error", "first_leave", "first_flip", "final_error"]]
    for path in a.traces:
        try:
            rows = list(csv.DictReader(open(path)))
            episodes = {}
            for r in rows:
                episodes.setdefault(int(r["episode"]), []).append(r)
            for k in sorted(episodes):
                ep = episodes[k]
                err = [float(r["view_error"]) for r in ep]
                pitch = [abs(float(r["proprio_1"])) for r in ep]
                near = first(err, lambda e: e < a.near)
                leave = None if near is None else first(err, lambda e: e > a.leave, near)
                flip = first(pitch, lambda x: x > a.flip)
                window = err[50:300] or err
                cells = [near, statistics.median(window), leave, flip]
                table.append([os.path.basename(path), k, len(ep), f"{sum(float(r['reward']) for r in ep):.4f}"] +
                             ["" if c is None else (f"{c:.4f}" if isinstance(c, float) else c) for c in cells] + [f"{err[-1]:.4f}"])
        except (OSError, KeyError, ValueError) as e:  # nothing is printed but this line
            print(f"trace-summary: '{path}': {e}", file=sys.stderr)
            sys.exit(2)
    csv.writer(sys.stdout, lineterminator="\n").writerows(table)


if __name__ == "__main__":
    main()
