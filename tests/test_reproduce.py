"""The one-command recipe (pad_mini.reproduce) through all four stages, on the tiny preset."""
import json
from dataclasses import replace

import pytest
import torch

from pad_mini.checkpoint import config_of, load_models, load_raw
from pad_mini.config import Phase, one_phase, preset
from pad_mini.data import fingerprint, load
from pad_mini.reproduce import RECIPES, main, paths, reproduce, ship


def test_recipes_are_the_two_cpu_presets_with_their_plan_setting():
    for dataset, name in RECIPES.items():
        cfg = preset(name)
        assert cfg.train.phases and cfg.train.steps == sum(p.steps for p in cfg.train.phases)
        assert cfg.plan.num_candidates == 64 and cfg.plan.top_k == 5 and cfg.plan.replan_every == 1
    assert preset("cpu-play").plan.refine_steps == 2 and preset("cpu-noisy").plan.refine_steps == 2
    assert preset("cpu-play").train.idm_latents == "refined" and preset("cpu-noisy").train.idm_latents == "encoded"
    assert paths("noisy", 2, 0, projector=False)["checkpoint"].name == "pad_cpu-noisy-noproj_seed2.pt"


def data_root(small_dataset, tmp_path):
    """A data folder holding the small dataset under the play recipe's name."""
    root = tmp_path / "data"
    (root / "datasets").mkdir(parents=True)
    (root / "datasets" / "cube-single-play-v0.npz").write_bytes(small_dataset.read_bytes())
    return root


def test_four_stages_run_then_resume_without_redoing_finished_work(small_dataset, tmp_path, capsys):
    root = data_root(small_dataset, tmp_path)
    tiny = preset("tiny")
    cfg = replace(tiny, train=replace(tiny.train, idm_final_steps=20, log_every=10,
                                      phases=(Phase(40, 1e-3, 1e-4), Phase(20, 2e-4, 2e-5, first_weight=4.0))),
                  plan=replace(tiny.plan, num_candidates=8, replan_every=8))
    kw = dict(root=root, episodes=1, threads=1, workers=1, progress=False, cfg=cfg)
    first = reproduce("play", seed=3, **kw)
    p = paths("play", 3, 0, root)
    assert p["checkpoint"].exists() and p["curve"].exists() and p["result"].exists()
    assert json.loads(p["result"].read_text())["overall_success"] == first["overall_success"]
    assert first["train_step"] == 60 and len(first["per_task"]) == 5
    assert first["dataset_fingerprint"] == fingerprint(load(small_dataset))   # the split it trained on
    stamp = p["checkpoint"].stat().st_mtime_ns
    p["result"].unlink()                                   # as if stopped during the protocol
    capsys.readouterr()
    again = reproduce("play", seed=3, **kw)
    assert "is complete" in capsys.readouterr().out and p["checkpoint"].stat().st_mtime_ns == stamp
    assert again["per_task"] == first["per_task"]          # the same episodes, read again

    p["result"].unlink()                                   # the recipe's plan setting changed after training:
    other = replace(cfg.plan, refine_steps=3)              # the read uses it, the run is not retrained
    third = reproduce("play", seed=3, **dict(kw, cfg=replace(cfg, plan=other)))
    assert third["planner"]["refine_steps"] == 3 and first["planner"]["refine_steps"] == cfg.plan.refine_steps
    assert p["checkpoint"].stat().st_mtime_ns == stamp

    shipped = ship("play", seed=3, root=root, plan=other)  # --ship: weights only, the same model
    assert shipped.name == "pad_cpu_cube-single-play.pt" and shipped.with_suffix(".log.jsonl").exists()
    small, full = load_raw(shipped), load_raw(p["checkpoint"])
    assert "optimizer" in full and not {"optimizer", "idm_optimizer", "rng"} & set(small)
    assert small["shipped_from"] == p["checkpoint"].name and small["step"] == full["step"]
    assert config_of(small).plan == other and config_of(small).train == config_of(full).train
    for a, b in zip(load_models(shipped)[1:3], load_models(p["checkpoint"])[1:3]):
        for (k, x), (_, y) in zip(a.state_dict().items(), b.state_dict().items()):
            assert torch.equal(x, y), k


def test_an_unfinished_run_is_not_shipped(small_dataset, tmp_path):
    root = data_root(small_dataset, tmp_path)
    from pad_mini.train import train
    tiny = preset("tiny")
    train(replace(tiny, train=replace(one_phase(tiny.train, steps=20), idm_final_steps=5)), root / "datasets" / "cube-single-play-v0.npz",
          paths("play", 0, 0, root)["checkpoint"], seed=0, progress=False, stop_at=10)
    with pytest.raises(ValueError, match="is not finished"):
        ship("play", root=root)
    assert not (root / "checkpoints" / "pad_cpu_cube-single-play.pt").exists()


def test_an_unknown_dataset_is_one_error_line(capsys):
    assert main(["--dataset", "cube"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown dataset 'cube'; choose one of play, noisy" in err[0]
