"""Only the validation split of a dataset, identical to the one `python -m pad_mini.data generate
--dataset NAME --episodes 1000 --seed 0 ...` writes beside the training file (its episodes 1000-1099),
for offline measurements on a checkout without the 20-minute training split.
Usage: .venv/bin/python data/logs/gen_val_only.py cube-single-play-v0 -> data/datasets/NAME-val.npz"""
import sys
from pathlib import Path

from pad_mini.data import KINDS, generate, save_atomic

name = sys.argv[1]
out = Path(f"data/datasets/{name}-val.npz")
if out.exists():
    sys.exit(f"error: {out} exists; remove it first to regenerate it")
arrays, _ = generate(KINDS[name], 100, 0, 1000, 1)
save_atomic(out, arrays)
print(f"wrote {out}: {len(arrays['observations'])} rows")
