"""Shrink a tqdm-heavy .out log before committing: keep every message line, and of the progress
bar only the frames at each 1,000th update and the last one. Usage: python data/logs/trim_log.py FILE..."""
import re
import sys

for path in sys.argv[1:]:
    frames = open(path, errors="replace").read().replace("\r", "\n").split("\n")
    keep = []
    for f in frames:
        m = re.search(r"\| (\d+)/(\d+) \[", f)
        if m:
            if int(m.group(1)) % 1000 == 0 and "loss=" in f or m.group(1) == m.group(2):
                keep.append(f)
        elif f.strip():
            keep.append(f)
    open(path, "w").write("\n".join(keep) + "\n")
