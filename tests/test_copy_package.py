"""What an instructor does: copy pad_mini/ alone into an empty folder and use it from there."""
import shutil
import subprocess
import sys
from pathlib import Path

SCRIPT = r"""
from dataclasses import replace
from pathlib import Path
import numpy as np
import pad_mini
assert Path(pad_mini.__file__).resolve().parent == Path.cwd().resolve() / "pad_mini", pad_mini.__file__
from pad_mini import Agent
from pad_mini.config import one_phase, preset
from pad_mini.data import generate, save_npz
from pad_mini.envs import make_eval_env
from pad_mini.train import train

arrays, _ = generate("play", episodes=2, seed=0, rows=60, progress=False)
save_npz(Path("cube-single-play-v0.npz"), arrays)
cfg = preset("tiny")
cfg = replace(cfg, train=replace(one_phase(cfg.train, steps=5), log_every=5, idm_final_steps=2))
train(cfg, "cube-single-play-v0.npz", "tiny.pt", progress=False)
agent = Agent.from_checkpoint("tiny.pt", num_candidates=8)
env = make_eval_env("cube-single-play-v0")
obs, info = env.reset(seed=0, options=dict(task_id=1))
agent.reset(info["goal"])
action = agent.act(obs)
assert action.shape == (5,) and np.all(np.abs(action) <= 1)
print("copied package ok")
"""


def test_the_package_works_copied_alone_outside_the_repository(tmp_path):
    shutil.copytree(Path(__file__).parents[1] / "pad_mini", tmp_path / "pad_mini",
                    ignore=shutil.ignore_patterns("__pycache__"))
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "copied package ok" in out.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cube-single-play-v0.npz", "pad_mini", "tiny.log.jsonl", "tiny.pt"]
