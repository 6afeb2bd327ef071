"""Compare a regenerated training log with a committed one, step by step (twenty-seventh session).

Both are ``NAME.log.jsonl`` files written by ``pad_mini.train``. For each logged update of the
``pad`` and ``idm`` phases present in both, and each numeric field but the wall time, it prints the
largest relative difference, and at which step, so a rerun on another CPU can be called the same run
(bit for bit: 0), the same run up to float rounding (tiny), or another draw.
Usage: .venv/bin/python data/logs/compare_train_logs.py COMMITTED.log.jsonl REGENERATED.log.jsonl [--from STEP]
"""
import argparse
import json


def rows(path, start):
    """``{(phase, step): row}`` of the logged updates at or after ``start``; g's steps after a cycle
    count from 1 again, so an ``idm`` row is keyed by the PaD step it follows, as "AFTER+step"."""
    out = {}
    for line in open(path):
        r = json.loads(line)
        at = r.get("after_step", r.get("step", -1))  # the PaD step the row belongs to
        if r.get("phase") in ("pad", "idm") and at >= start:
            out[(r["phase"], f"{r['after_step']}+{r['step']}" if "after_step" in r else r["step"])] = r
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("committed")
    ap.add_argument("regenerated")
    ap.add_argument("--from", dest="start", type=int, default=0, help="first step to compare")
    args = ap.parse_args()
    a, b = rows(args.committed, args.start), rows(args.regenerated, args.start)
    both = sorted(set(a) & set(b), key=lambda k: (k[0] != "pad", str(k[1]).zfill(12)))
    if not both:
        raise SystemExit(f"no logged step at or after {args.start} is in both files")
    print(f"{len(both)} logged steps in both ({len(a)} committed, {len(b)} regenerated), "
          f"steps {both[0][1]}-{both[-1][1]}")
    fields = sorted({k for key in both for k, v in a[key].items()
                     if isinstance(v, float) and k != "wall_time_s" and k in b[key]})
    for f in fields:
        worst = max(((abs(b[k][f] - a[k][f]) / max(abs(a[k][f]), 1e-12), k) for k in both if f in a[k]),
                    default=None)
        if worst:
            rel, (phase, step) = worst
            print(f"{f:>14}: largest relative difference {rel:.2e} ({phase} step {step}: "
                  f"{a[(phase, step)][f]:.8g} committed, {b[(phase, step)][f]:.8g} regenerated)")


if __name__ == "__main__":
    main()
