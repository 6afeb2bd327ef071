"""Bad input gets one line saying what was wrong and what to do, exit status 2, and no file changed."""
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from pad_mini import Agent
from pad_mini.data import main as data_main
from pad_mini.evaluate import main as evaluate_main
from pad_mini.train_cli import main as train_main

REPO = Path(__file__).parents[1]


def one_error_line(capsys) -> str:
    err = [l for l in capsys.readouterr().err.splitlines() if l.strip()]
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


@pytest.mark.parametrize("flags, says", [
    (["--preset", "foo"], "unknown preset 'foo'; choose one of cpu-noisy, cpu-play, lecture-play, paper, tiny"),
    (["--steps", "0"], "steps must be a positive integer"),
    (["--batch-size", "-4"], "batch_size must be a positive integer"),
    (["--lr", "0"], "lr must be positive"),
    (["--refine-steps", "0"], "refine_steps must be a positive integer"),
])
def test_train_refuses_bad_settings_before_writing(flags, says, small_dataset, tmp_path, capsys):
    out = tmp_path / "run.pt"
    assert train_main(["--dataset", str(small_dataset), "--preset", "tiny", "--out", str(out)] + flags) == 2
    assert says in one_error_line(capsys)
    assert not out.exists() and not out.with_suffix(".log.jsonl").exists()


def test_a_text_file_as_dataset_is_named(tmp_path, capsys):
    text = tmp_path / "notes.npz"
    text.write_text("not a dataset\n")
    assert train_main(["--dataset", str(text), "--preset", "tiny", "--out", str(tmp_path / "x.pt")]) == 2
    assert "is not a dataset file" in one_error_line(capsys)
    assert text.read_text() == "not a dataset\n"


@pytest.mark.parametrize("flag, value", [("--episodes", "0"), ("--workers", "0"), ("--rows", "1")])
def test_generate_refuses_empty_datasets(flag, value, tmp_path, capsys):
    out = tmp_path / "cube-single-play-v0.npz"
    assert data_main(["generate", "--dataset", "cube-single-play-v0", "--out", str(out), flag, value]) == 2
    assert f"{flag} must be at least" in one_error_line(capsys)
    assert not out.exists()


@pytest.mark.parametrize("flags, says", [
    (["--episodes", "0"], "must each be at least 1"),
    (["--envs", "0"], "must each be at least 1"),
    (["--workers", "0"], "must each be at least 1"),
    (["--num-candidates", "8", "--top-k", "20"], "top_k=20 is larger than num_candidates=8"),
    (["--refine-steps", "0"], "refine_steps must be a positive integer"),
    (["--tasks", "7"], "unknown task ids [7]"),
    (["--tasks", "1", "1"], "tasks [1] are given more than once"),
    (["--seed", "-1"], "--seed must be an integer in [0, 2**63), got -1"),
    (["--seed", str(2**64)], "--seed must be an integer in [0, 2**63)"),
    (["--replan-every", "9"], "replan_every=9 is more than the plan's H=8 latents"),
])
def test_evaluate_refuses_bad_settings_and_keeps_the_old_result(flags, says, tiny_checkpoint, tmp_path, capsys):
    out = tmp_path / "result.json"
    out.write_text('{"overall_success": 0.5}')
    assert evaluate_main(["--checkpoint", str(tiny_checkpoint[0]), "--out", str(out), "--overwrite"] + flags) == 2
    assert says in one_error_line(capsys)
    assert out.read_text() == '{"overall_success": 0.5}'


def test_bf16_on_a_cpu_without_it_is_refused_before_any_work(tiny_checkpoint, tmp_path, capsys, monkeypatch):
    import pad_mini.planner

    monkeypatch.setattr(pad_mini.planner, "cpu_has_bf16", lambda: False)
    out = tmp_path / "result.json"
    out.write_text('{"overall_success": 0.5}')
    assert evaluate_main(["--checkpoint", str(tiny_checkpoint[0]), "--out", str(out), "--bf16", "--overwrite"]) == 2
    assert "no native bfloat16 matmuls" in one_error_line(capsys)
    assert out.read_text() == '{"overall_success": 0.5}'
    with pytest.raises(ValueError, match="plan without --bf16"):
        Agent.from_checkpoint(tiny_checkpoint[0], device="cpu", bf16=True)
    monkeypatch.setattr(pad_mini.planner, "cpu_has_bf16", lambda: True)
    assert Agent.from_checkpoint(tiny_checkpoint[0], device="cpu", bf16=True).planner.bf16


def test_agent_refuses_top_k_above_candidates_and_unknown_settings(tiny_checkpoint):
    with pytest.raises(ValueError, match="top_k=9 is larger than num_candidates=4"):
        Agent.from_checkpoint(tiny_checkpoint[0], num_candidates=4, top_k=9)
    with pytest.raises(TypeError, match="unknown planner settings"):
        Agent.from_checkpoint(tiny_checkpoint[0], beam_width=3)
    agent = Agent.from_checkpoint(tiny_checkpoint[0], num_candidates=4, top_k=2)
    agent.reset(np.zeros(28))
    with pytest.raises(ValueError, match=r"obs must have shape \(28,\)"):
        agent.act(np.zeros((2, 28)))


def test_make_lab_allows_root_only_as_root():
    out = subprocess.run(["make", "-n", "lab", "STAMP="], cwd=REPO, capture_output=True, text=True, check=True).stdout
    assert "jupyter lab" in out
    assert ("--allow-root" in out) == (os.geteuid() == 0)
