"""Two results on the same scenes (same eval seed), episode by episode: how many succeed for both,
for the first only and for the second only (twenty-ninth session, G7 against G2).
Usage: .venv/bin/python data/logs/paired_outcomes.py A.json B.json"""
import json
import sys

a, b = ([e for t in json.load(open(f))["per_task"].values() for e in t["episodes"]] for f in sys.argv[1:3])
if [e["seed"] for e in a] != [e["seed"] for e in b]:
    sys.exit("error: the two results are not of the same episodes (another eval seed or task set)")
print(f"{sys.argv[1]} (A) against {sys.argv[2]} (B), {len(a)} episodes: both succeed "
      f"{sum(x['success'] and y['success'] for x, y in zip(a, b))}, A only "
      f"{sum(x['success'] and not y['success'] for x, y in zip(a, b))}, B only "
      f"{sum(y['success'] and not x['success'] for x, y in zip(a, b))}")
