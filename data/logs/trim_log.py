"""Shrink a tqdm-heavy .out log before committing: keep every message line, and of the progress
bar only the frames at each 1,000th update and the last one (also when the run was stopped before
its end). Usage: python data/logs/trim_log.py FILE..."""
import re
import sys

for path in sys.argv[1:]:
    frames = open(path, errors="replace").read().replace("\r", "\n").split("\n")
    keep, last = [], None
    for f in frames:
        m = re.search(r"\| (\d+)/(\d+) \[", f)
        if m:
            last = f
            if int(m.group(1)) % 1000 == 0 and "loss=" in f or m.group(1) == m.group(2):
                keep.append(f)
        elif f.strip():
            if last is not None and (not keep or keep[-1] != last):
                keep.append(last)   # a bar's last frame, before the message that follows it
            last = None
            keep.append(f)
    if last is not None and (not keep or keep[-1] != last):
        keep.append(last)   # the run stopped before its bar's end
    open(path, "w").write("\n".join(keep) + "\n")
