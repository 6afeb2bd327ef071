"""GCBC, the Table 1 baseline: it learns the recorded actions and runs through the same evaluator."""
import json

import pytest
import torch
import torch.nn.functional as F

from pad_mini.baselines import GCBCConfig, load_gcbc_agent, main as gcbc_main, train_gcbc
from pad_mini.evaluate import evaluate, main as evaluate_main


def test_gcbc_fits_the_actions_and_is_evaluated_by_the_protocol(small_dataset, tmp_path):
    cfg = GCBCConfig(hidden=(64, 64), steps=300, batch_size=64, windows="tiny", log_every=100)
    out = tmp_path / "gcbc.pt"
    ck = train_gcbc(cfg, small_dataset, out, progress=False)
    rows = [json.loads(l) for l in out.with_suffix(".log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [100, 200, 300] and ck["step"] == 300
    agent = load_gcbc_agent(out)
    from pad_mini import data
    ds = data.load(small_dataset)
    obs, act = torch.as_tensor(ds["observations"][:400]), torch.as_tensor(ds["actions"][:400])
    goal = torch.as_tensor(ds["observations"][40:440])               # the state 40 steps later
    with torch.no_grad():
        pred = agent.policy(agent.norm(obs), agent.norm(goal))
    assert F.mse_loss(pred, act) < F.mse_loss(torch.zeros_like(act) + act.mean(0), act)  # beats the mean action
    res = evaluate(out, episodes=2, tasks=[1], n_envs=2, progress=False)
    assert res["planner"] == {"gcbc": True} and len(res["per_task"]["1"]["episodes"]) == 2
    with pytest.raises(ValueError, match="no plan settings"):
        evaluate(out, episodes=1, tasks=[1], progress=False, top_k=3)
    assert evaluate_main(["--checkpoint", str(out), "--out", str(tmp_path / "r.json"), "--episodes", "0"]) == 2


def test_gcbc_cli_refuses_bad_input_and_keeps_files(small_dataset, tmp_path, capsys):
    out = tmp_path / "g.pt"
    assert gcbc_main(["--dataset", str(small_dataset), "--out", str(out), "--steps", "0"]) == 2
    assert "must be positive" in capsys.readouterr().err and not out.exists()
    out.write_text("keep")
    assert gcbc_main(["--dataset", str(small_dataset), "--out", str(out), "--steps", "5"]) == 2
    assert "exists" in capsys.readouterr().err and out.read_text() == "keep"
