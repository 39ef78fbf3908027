#!/usr/bin/env python3
"""Writes benchmarks/report/published_curves.csv, the published learning curves that
`sensorbench report` holds the true-reward controls against (issue 16), from the public score
files of the two papers' repositories, checked out as git mirrors:

  Dreamer v1 (official, 5 seeds):  danijar/dreamer scores/dreamer.json, tasks dmc_cheetah_run and
                                   dmc_walker_walk, every point up to 1.005M env steps
  DrQ-v2 (10 seeds):               facebookresearch/drqv2 curves/dmc_{cheetah_run,walker_walk}.csv,
                                   agent DrQ-v2, every frame up to 500k

Env steps count action repeat in both (AR 2), as this suite's do. Each row is the mean over
the seeds at that step.
  scripts/extract-published-curves.py DREAMER_MIRROR DRQV2_MIRROR
"""
import collections
import csv
import io
import json
import subprocess
import sys


def show(repo, path):
    return subprocess.check_output(["git", "-C", repo, "show", "HEAD:" + path]).decode()


def commit(repo):
    return subprocess.check_output(["git", "-C", repo, "rev-parse", "--short", "HEAD"]).decode().strip()


def main(dreamer_repo, drqv2_repo):
    rows = []
    runs = json.loads(show(dreamer_repo, "scores/dreamer.json"))
    for task, env in (("dmc_cheetah_run", "cheetah"), ("dmc_walker_walk", "walker")):
        seeds = [r for r in runs if r["task"] == task and r["method"] == "dreamer"]
        source = f"danijar/dreamer@{commit(dreamer_repo)} scores/dreamer.json {task} (Dreamer v1 official: {len(seeds)} seeds)"
        for i, x in enumerate(seeds[0]["xs"]):
            if x > 1005000:
                break
            ys = [s["ys"][i] for s in seeds]
            rows.append((env, "dreamer", int(x), sum(ys) / len(ys), len(ys), source))
    for task, env in (("cheetah_run", "cheetah"), ("walker_walk", "walker")):
        path = f"curves/dmc_{task}.csv"
        by_frame = collections.defaultdict(list)
        for r in csv.DictReader(io.StringIO(show(drqv2_repo, path))):
            if r["agent"] == "DrQ-v2":
                by_frame[int(float(r["frame"]))].append(float(r["episode_reward"]))
        n = max(len(v) for v in by_frame.values())
        source = f"facebookresearch/drqv2@{commit(drqv2_repo)} {path} (DrQ-v2: {n} seeds)"
        for f in sorted(by_frame):
            if f <= 500000:
                ys = by_frame[f]
                rows.append((env, "drq", f, sum(ys) / len(ys), len(ys), source))
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["env", "method", "env_step", "published_mean", "seeds", "source"])
    for env, method, step, mean, seeds, source in rows:
        w.writerow([env, method, step, f"{mean:.4f}", seeds, source])
    with open("benchmarks/report/published_curves.csv", "w") as f:
        f.write(out.getvalue())
    print(f"wrote benchmarks/report/published_curves.csv ({len(rows)} points)")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: scripts/extract-published-curves.py DREAMER_MIRROR DRQV2_MIRROR")
    main(sys.argv[1], sys.argv[2])
