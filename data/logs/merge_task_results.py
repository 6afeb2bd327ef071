"""One result from reads of the same checkpoint and settings on disjoint task lists (thirty-sixth
session: a read split over the two cores, tasks 1-3 on one and 4-5 on the other). Each task reseeds
its planner and its episodes, so the merge equals one read of all the tasks
(`pad_mini.analysis.merge_results`); the parts' commands are kept in ``commands``.
Usage: .venv/bin/python data/logs/merge_task_results.py PART.json PART.json [...] --out RESULT.json"""
import argparse
import json
import sys
from pathlib import Path

from pad_mini.analysis import merge_results

ap = argparse.ArgumentParser()
ap.add_argument("parts", nargs="+")
ap.add_argument("--out", required=True)
args = ap.parse_args()
parts = [json.load(open(p)) for p in args.parts]
same = ("checkpoint_sha256", "seed", "episodes_per_task", "planner", "env")
for p, res in zip(args.parts[1:], parts[1:]):
    bad = [k for k in same if res.get(k) != parts[0].get(k)]
    if bad:
        sys.exit(f"error: {p} differs from {args.parts[0]} in {bad}: only reads of one checkpoint "
                 "with one setting merge")
tasks = [t for res in parts for t in res["per_task"]]
if len(tasks) != len(set(tasks)):
    sys.exit(f"error: the parts share tasks ({sorted(tasks)}); give reads of disjoint task lists")
out = Path(args.out)
if out.exists():
    sys.exit(f"error: {out} exists; remove it first if it should be rebuilt")
res = dict(merge_results(parts), commands=[r["command"] for r in parts], merged_from=args.parts,
           command="python data/logs/merge_task_results.py " + " ".join(args.parts) + f" --out {out}")
out.write_text(json.dumps(res, indent=1))
print(f"{out}: tasks {res['tasks']}, success {res['overall_success']:.2f}")
