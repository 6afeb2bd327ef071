"""Two results on the same scenes (same eval seed), episode by episode: how many succeed for both,
for the first only and for the second only (twenty-ninth session, G7 against G2). Given several
pairs (A1 B1 A2 B2 ...), also their sum and the exact two-sided sign test on the episodes that
differ: the chance of a split at least that uneven if A and B were equally good (thirtieth session).
A read stopped before its last task (a .partial.json) is paired on the tasks both files hold
(thirty-sixth session); the tasks used are printed.
Usage: .venv/bin/python data/logs/paired_outcomes.py A.json B.json [A2.json B2.json ...]"""
import json
import sys
from math import comb


def per_task(path):
    return json.load(open(path))["per_task"]


def episodes(tasks, shared):
    return [e for k in shared for e in tasks[k]["episodes"]]


files = sys.argv[1:]
if len(files) < 2 or len(files) % 2:
    sys.exit("error: give the results in pairs, A.json B.json [A2.json B2.json ...]")
total = [0, 0, 0]
for fa, fb in zip(files[::2], files[1::2]):
    ta, tb = per_task(fa), per_task(fb)
    shared = sorted(set(ta) & set(tb), key=int)
    if not shared:
        sys.exit(f"error: {fa} and {fb} share no task; pair reads of the same tasks")
    a, b = episodes(ta, shared), episodes(tb, shared)
    if [e["seed"] for e in a] != [e["seed"] for e in b]:
        sys.exit(f"error: {fa} and {fb} are not of the same episodes (another eval seed or task set)")
    counts = [sum(x["success"] and y["success"] for x, y in zip(a, b)),
              sum(x["success"] and not y["success"] for x, y in zip(a, b)),
              sum(y["success"] and not x["success"] for x, y in zip(a, b))]
    total = [t + c for t, c in zip(total, counts)]
    print(f"{fa} (A) against {fb} (B), {len(a)} episodes"
          f"{'' if len(shared) == len(set(ta) | set(tb)) else ' (tasks ' + ' '.join(shared) + ')'}: both succeed {counts[0]}, A only "
          f"{counts[1]}, B only {counts[2]}")
if len(files) > 2:
    n, k = total[1] + total[2], min(total[1], total[2])
    p = min(1.0, 2 * sum(comb(n, i) for i in range(k + 1)) / 2 ** n) if n else 1.0
    print(f"all {len(files) // 2} pairs: both succeed {total[0]}, A only {total[1]}, B only {total[2]}; "
          f"exact two-sided sign test on the {n} that differ: p = {p:.3f}")
