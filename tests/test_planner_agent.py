"""Alg. 2, the agent API and the evaluator, end to end on a tiny model trained in fast mode."""
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from pad_mini import Agent
from pad_mini.agent import load_batch_agent
from pad_mini.checkpoint import load_models
from pad_mini.evaluate import evaluate, main as evaluate_main, run_episodes
from pad_mini.planner import pad_past, past_rows

SHIPPED = sorted(Path(__file__).parents[1].glob("data/checkpoints/pad_cpu_cube-single-*.pt"))


def test_planner_returns_alg2_outputs(tiny_checkpoint):
    agent = load_batch_agent(tiny_checkpoint[0], num_candidates=24, top_k=3)
    pl = agent.planner
    mc = pl.model.cfg
    past = torch.randn(2, 1, 28)
    plan = pl.plan(past, torch.randn(2, 28))
    assert plan.lam.shape == plan.energy.shape == (2, 24)
    assert ((plan.lam >= 0) & (plan.lam <= 1)).all()
    assert plan.z_plan.shape == (2, mc.horizon, mc.latent_dim)
    assert len(plan.latents) == pl.cfg.refine_steps + 1 and plan.latents[0].shape == (2, 24, mc.horizon, mc.latent_dim)
    for e in range(2):  # the chosen plan is one of the K lowest energies (Alg. 2, lines 10-12)
        lowest = torch.argsort(plan.energy[e])[:3]
        assert plan.chosen[e] in lowest and set(plan.top_k[e].tolist()) == set(lowest.tolist())
        assert torch.equal(plan.z_plan[e], plan.latents[-1][e, plan.chosen[e]])
    assert plan.actions.shape == (2, pl.cfg.replan_every * mc.stride, 5)
    assert plan.actions.abs().max() <= 1



def test_past_padding_repeats_the_earliest_state():
    past = torch.arange(2.0)[None, :, None]  # (1, 2, 1)
    assert pad_past(past, 4).flatten().tolist() == [0.0, 0.0, 0.0, 1.0]
    assert pad_past(torch.arange(6.0)[None, :, None], 4).flatten().tolist() == [2.0, 3.0, 4.0, 5.0]


def test_past_rows_are_strided_back_from_t_and_stay_in_the_episode():
    assert past_rows(10, 3, 4) == [1, 4, 7, 10]
    assert past_rows(10, 3, 4, first=5) == [7, 10]    # rows before the episode's first are left out
    assert past_rows(1, 3, 4) == [1]                  # pad_past edge-pads it to P_max



def test_agent_api(tiny_checkpoint):
    from pad_mini.envs import make_eval_env

    agent = Agent.from_checkpoint(tiny_checkpoint[0], device=None, seed=0, num_candidates=16,
                                  top_k=2, refine_steps=1, replan_every=2)
    env = make_eval_env("cube-single-play-v0")
    obs, info = env.reset(seed=0, options=dict(task_id=1))
    with pytest.raises(RuntimeError, match="reset"):
        agent.act(obs)
    with pytest.raises(ValueError, match="shape"):
        agent.reset(np.zeros(5))
    agent.reset(info["goal"])
    with pytest.raises(ValueError, match=r"obs must have shape \(28,\)"):
        agent.act(np.zeros(27))
    for _ in range(6):
        a = agent.act(obs)
        assert a.shape == (5,) and np.all(np.abs(a) <= 1)
        obs, *_ = env.step(a)
    assert agent.last_plan is not None and agent.last_plan.lam.shape == (1, 16)
    # replan_every=2 transitions of stride-s latents: one plan serves 2*s steps
    assert agent._agent.plan_calls == int(np.ceil(6 / (2 * agent.planner.model.cfg.stride)))
    with pytest.raises(TypeError, match="unknown planner settings"):
        Agent.from_checkpoint(tiny_checkpoint[0], beam_width=3)



def test_same_seed_same_episodes(tiny_checkpoint):
    runs = []
    for _ in range(2):
        agent = load_batch_agent(tiny_checkpoint[0], seed=7, num_candidates=16)
        recs, _ = run_episodes(agent, "cube-single-play-v0", 2, [11, 12], max_steps=12)
        runs.append(recs)
    assert runs[0] == runs[1]



def test_evaluate_one_short_episode_end_to_end(tiny_checkpoint, tmp_path):
    out = tmp_path / "res.json"
    rc = evaluate_main(["--checkpoint", str(tiny_checkpoint[0]), "--episodes", "1", "--tasks", "3",
                        "--num-candidates", "8", "--replan-every", "4", "--video-dir", str(tmp_path / "v"),
                        "--workers", "1", "--out", str(out)])
    assert rc == 0
    res = json.loads(out.read_text())
    ep = res["per_task"]["3"]["episodes"][0]
    assert 1 <= ep["length"] <= 200 and isinstance(ep["success"], bool)
    assert 0.0 <= ep["min_reach"] < 10.0 and 0 <= ep["contact_steps"] <= ep["length"]
    steps = [t for t, _ in ep["lambda_chosen"]]            # one entry per plan call: every N*s = 8 steps
    assert steps == list(range(0, ep["length"], 8)) and all(0 <= l <= 1 for _, l in ep["lambda_chosen"])
    assert res["per_task"]["3"]["contact_rate"] == float(ep["contact_steps"] > 0)
    assert res["overall_success"] == res["per_task"]["3"]["success_rate"]
    assert res["plan_calls"] > 0 and res["git_commit"] and res["config"]["name"] == "tiny"
    assert res["planner"]["num_candidates"] == 8 and res["planner"]["replan_every"] == 4
    assert (tmp_path / "v" / "task3.mp4").exists()


def test_two_workers_give_the_same_episodes_as_one(tiny_checkpoint):
    """Each batch of a task reseeds the planner itself, so splitting batches across processes
    changes nothing that is counted (3 episodes in batches of 2: two batches, one of them short)."""
    kw = dict(episodes=3, tasks=[1, 4], n_envs=2, progress=False, num_candidates=8, replan_every=8)
    one = evaluate(tiny_checkpoint[0], workers=1, **kw)
    two = evaluate(tiny_checkpoint[0], workers=2, **kw)
    for t in ("1", "4"):
        assert one["per_task"][t]["episodes"] == two["per_task"][t]["episodes"]
    assert one["overall_success"] == two["overall_success"] and one["plan_calls"] == two["plan_calls"]


def test_an_interrupted_evaluation_resumes_with_the_same_episodes(tiny_checkpoint, tmp_path):
    """A protocol read killed after its first batch, run again, reads only the missing batches and
    gives the uninterrupted read's episodes; another plan setting ignores what the file holds."""
    kw = dict(episodes=2, tasks=[1, 2], n_envs=2, progress=False, num_candidates=8, replan_every=8, workers=1)
    partial = tmp_path / "res.json.partial.jsonl"
    whole = evaluate(tiny_checkpoint[0], partial=partial, **kw)
    first, second = partial.read_text().splitlines()
    partial.write_text(first + "\n" + second[: len(second) // 2])   # killed while writing task 2's batch
    resumed = evaluate(tiny_checkpoint[0], partial=partial, **kw)
    assert resumed["resumed_batches"] == 1
    for t in ("1", "2"):
        assert resumed["per_task"][t]["episodes"] == whole["per_task"][t]["episodes"]
    assert evaluate(tiny_checkpoint[0], partial=partial, **kw)["resumed_batches"] == 2
    other = evaluate(tiny_checkpoint[0], partial=partial, **dict(kw, tasks=[1], num_candidates=4))
    assert other["resumed_batches"] == 0


@pytest.mark.skipif(not SHIPPED, reason="no shipped checkpoint in data/checkpoints")
@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_checkpoint_loads_and_plans(path):
    assert path.stat().st_size < 20e6  # weights only
    cfg, *_ = load_models(path)
    assert cfg.plan.refine_steps >= cfg.train.refine_steps and cfg.plan.num_candidates >= cfg.plan.top_k
    agent = Agent.from_checkpoint(path, num_candidates=32)
    from pad_mini.envs import make_eval_env

    env = make_eval_env("cube-single-play-v0")
    obs, info = env.reset(seed=0, options=dict(task_id=1))
    agent.reset(info["goal"])
    a = agent.act(obs)
    assert a.shape == (5,) and np.isfinite(a).all()
