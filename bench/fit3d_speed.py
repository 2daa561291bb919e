#!/usr/bin/python3
"""Speed of the 3D method's fit (tilted cylinders), against a baseline build.

    /usr/bin/python3 bench/fit3d_speed.py [--hexmesh BIN] [--baseline OLD_BIN] [--threads 1,2]
                                          [--cases 0,2,11,... | all]

Meshes cases of the README's 117 tilted cylinders (bench/tilted_cylinders.py: cases 0-8 are
its nine, case 9 + 12 k + j the j-th of `--random 12 --seed S` for the k-th S of 61 7 11 23
31 41 53 71 83, the numbering of bench/results/2026-12-21-*.txt) one at a time, each with `BIN mesh MODEL --local -q --stats-json` and every
`--attempt-threads` of --threads, and with the baseline build (its own defaults, without the
flag) when given. Prints per case the attempts, hexes, min scaled Jacobian, rim nodes off, the
staircase turns cut (fit.feature_corners_cut) and the wall time of each run, and whether every run's report is the same (all but the times).
The default cases need 1, 2, 4, 6, 10 and 17 attempts. Last lines: the total wall time per
run kind and the ratios to the first one, and the sums of rim nodes off and turns cut with the
cases that have any (`--threads 2 --cases all`: the figures of all 117). Exit status 0 when every report agrees, 1 otherwise.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.dont_write_bytecode = True
import tilted_cylinders as tc  # noqa: E402

SEEDS = (61, 7, 11, 23, 31, 41, 53, 71, 83)  # the order of the results files' case numbers
DEFAULT_CASES = "0,2,11,12,3,5,7,1,20,24,53"


def the_117():
    cases = list(tc.CASES)
    for s in SEEDS:
        cases += tc.random_cases(12, s)
    return cases


def without_times(d):
    if isinstance(d, dict):
        return {k: without_times(v) for k, v in d.items() if k not in ("seconds", "stage_seconds")}
    if isinstance(d, list):
        return [without_times(x) for x in d]
    return d


def run(binary, model_path, stats_path, extra):
    t = time.monotonic()
    r = subprocess.run([binary, "mesh", model_path, "--local", "-q", "--stats-json", stats_path, *extra],
                       capture_output=True, text=True)
    wall = time.monotonic() - t
    if r.returncode != 0:
        raise SystemExit(f"{binary} failed on {model_path}: {r.stderr.strip()}")
    with open(stats_path) as f:
        return wall, json.load(f)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hexmesh", default=os.path.join(tc.ROOT, "build", "client", "hexmesh"))
    ap.add_argument("--baseline", help="another build's hexmesh, run with its defaults")
    ap.add_argument("--threads", default="1,2", help="--attempt-threads values to run (default 1,2)")
    ap.add_argument("--cases", default=DEFAULT_CASES,
                    help=f"case numbers of the 117, or all (default {DEFAULT_CASES})")
    args = ap.parse_args()
    cases = the_117()
    numbers = range(len(cases)) if args.cases == "all" else [int(x) for x in args.cases.split(",")]
    off_sum = cut_sum = cases_off = 0
    worst = 1.0
    kinds = ([("baseline", args.baseline, [])] if args.baseline else []) + [
        (f"threads {t}", args.hexmesh, ["--attempt-threads", t]) for t in args.threads.split(",")]
    totals = {k: 0.0 for k, _, _ in kinds}
    all_same = True
    print("case  attempts  hexes    min SJ  rim off  cut  " + "  ".join(f"{k:>11}" for k, _, _ in kinds) + "  reports")
    with tempfile.TemporaryDirectory() as tmp:
        for n in numbers:
            model_path = os.path.join(tmp, f"{n}.json")
            with open(model_path, "w") as f:
                json.dump(tc.model(cases[n]), f)
            walls, reports = [], []
            for kind, binary, extra in kinds:
                wall, stats = run(binary, model_path, os.path.join(tmp, f"{n}.stats.json"), extra)
                walls.append(wall)
                totals[kind] += wall
                reports.append(without_times(stats))
            same = all(r == reports[0] for r in reports)
            all_same = all_same and same
            st = reports[-1]
            fit = st["fit"]
            off, cut = fit.get("feature_nodes_released", 0), fit.get("feature_corners_cut", 0)
            off_sum, cut_sum, cases_off = off_sum + off, cut_sum + cut, cases_off + (off + cut > 0)
            worst = min(worst, st["scaled_jacobian"]["min"])
            print(f"{n:4d}  {fit['attempts']:8d}  {st['hexes']:7d}  {st['scaled_jacobian']['min']:.3f}   "
                  f"{off:3d}/{fit['feature_nodes']:<3d} {cut:4d} " +
                  "  ".join(f"{w:9.1f} s" for w in walls) + ("  same" if same else "  DIFFER"), flush=True)
    first = kinds[0][0]
    print("total wall: " + ", ".join(f"{k} {totals[k]:.1f} s" for k, _, _ in kinds))
    if len(kinds) > 1:
        print("ratio to " + first + ": " + ", ".join(f"{k} {totals[k] / totals[first]:.2f}" for k, _, _ in kinds[1:]))
    print(f"rim nodes off {off_sum}, turns cut {cut_sum}, in {cases_off} of {len(numbers)} cases; worst min SJ {worst:.3f}")
    return 0 if all_same else 1


if __name__ == "__main__":
    sys.exit(main())
