"""Alg. 2, the agent API and the evaluator, end to end on a tiny model trained in fast mode."""
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from pad_mini import Agent
from pad_mini.analysis import KINDS, checkpoint_path
from pad_mini.agent import load_batch_agent
from pad_mini.config import PaDConfig, preset
from pad_mini.evaluate import evaluate, main as evaluate_main, run_episodes
from pad_mini.planner import pad_past, shift_plan

SHIPPED = sorted(Path(__file__).parents[1].glob("data/checkpoints/pad_*.pt"))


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


def test_lambda_scale_sharpens_the_selection(tiny_checkpoint):
    """Alg. 2, line 11 with logits -scale * lambda: a huge scale always takes the top K's lowest lambda."""
    picks_lowest = []
    for scale in (1.0, 1e6):
        agent = load_batch_agent(tiny_checkpoint[0], seed=3, num_candidates=24, top_k=5, lambda_scale=scale)
        lowest = []
        for _ in range(4):
            plan = agent.planner.plan(torch.randn(6, 1, 28), torch.randn(6, 28), record=False)
            lam_top = plan.lam.gather(1, plan.top_k)                               # (E, K)
            assert all(c in t for c, t in zip(plan.chosen.tolist(), plan.top_k.tolist()))
            lowest += (plan.chosen == plan.top_k.gather(1, lam_top.argmin(1, keepdim=True)).squeeze(1)).tolist()
        picks_lowest.append(np.mean(lowest))
    assert picks_lowest[1] == 1.0 and picks_lowest[0] < 1.0   # the paper's scale 1 is a mild preference
    for bad in (-1.0, float("inf"), float("nan")):
        with pytest.raises(ValueError, match="lambda_scale"):
            load_batch_agent(tiny_checkpoint[0], lambda_scale=bad)


def test_on_step_sees_every_step_and_the_plan_in_force(tiny_checkpoint):
    """run_episodes' hook: one Step per env step, with the plan whose decoded actions it executes."""
    steps = []
    kw = dict(seed=5, num_candidates=8, replan_every=1)
    recs, _ = run_episodes(load_batch_agent(tiny_checkpoint[0], **kw), "cube-single-play-v0", 1, [3, 4],
                           max_steps=10, on_step=steps.append)
    plain, _ = run_episodes(load_batch_agent(tiny_checkpoint[0], **kw), "cube-single-play-v0", 1, [3, 4],
                            max_steps=10)
    assert recs == plain                                        # the hook changes nothing that is counted
    n = load_batch_agent(tiny_checkpoint[0], **kw).planner.model.cfg.stride  # actions per plan (N=1)
    for env in (0, 1):
        mine = [s for s in steps if s.env == env]
        assert [s.t for s in mine] == list(range(recs[env]["length"]))
        assert [s.replanned for s in mine] == [s.t % n == 0 for s in mine]
        for s, nxt in zip(mine, mine[1:]):
            assert np.array_equal(s.next_obs, nxt.obs)          # consecutive states of one episode
        for s in mine:
            assert np.allclose(s.action, s.plan.actions[0, s.t % n].numpy())


def test_past_padding_repeats_the_earliest_state():
    past = torch.arange(2.0)[None, :, None]  # (1, 2, 1)
    assert pad_past(past, 4).flatten().tolist() == [0.0, 0.0, 0.0, 1.0]
    assert pad_past(torch.arange(6.0)[None, :, None], 4).flatten().tolist() == [2.0, 3.0, 4.0, 5.0]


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
    for _ in range(6):
        a = agent.act(obs)
        assert a.shape == (5,) and np.all(np.abs(a) <= 1)
        obs, *_ = env.step(a)
    assert agent.last_plan is not None and agent.last_plan.lam.shape == (1, 16)
    # replan_every=2 transitions of stride-s latents: one plan serves 2*s steps
    assert agent._agent.plan_calls == int(np.ceil(6 / (2 * agent.planner.model.cfg.stride)))
    with pytest.raises(TypeError, match="unknown planner settings"):
        Agent.from_checkpoint(tiny_checkpoint[0], beam_width=3)


def test_act_steps_replans_every_env_step(tiny_checkpoint):
    """act_steps=1: one plan per env step, each executing the first decoded action of its chunk."""
    from pad_mini.envs import make_eval_env

    agent = Agent.from_checkpoint(tiny_checkpoint[0], seed=0, num_candidates=8, act_steps=1)
    env = make_eval_env("cube-single-play-v0")
    obs, info = env.reset(seed=0, options=dict(task_id=2))
    agent.reset(info["goal"])
    for _ in range(5):
        a = agent.act(obs)
        assert np.allclose(a, agent.last_plan.actions[0, 0].numpy())
        obs, *_ = env.step(a)
    assert agent._agent.plan_calls == 5


def test_shift_plan_drops_the_executed_transitions():
    z = torch.arange(4.0)[None, :, None]  # (1, H=4, 1)
    assert shift_plan(z, 1).flatten().tolist() == [1.0, 2.0, 3.0, 3.0]
    assert shift_plan(z, 2).flatten().tolist() == [2.0, 3.0, 3.0, 3.0]


def test_warm_start_seeds_candidates_from_the_previous_plan(tiny_checkpoint):
    """warm_start=W: W candidates per env start near its shifted previous plan, the rest from noise."""
    from pad_mini.envs import make_eval_env

    agent = load_batch_agent(tiny_checkpoint[0], seed=0, num_candidates=8, warm_start=3)
    pl, s = agent.planner, agent.stride
    z0 = torch.randn(2, 8, pl.model.cfg.horizon, pl.model.cfg.latent_dim)
    warm = torch.full(z0.shape[:1] + z0.shape[2:], float("nan"))
    warm[1] = 5.0                                              # env 0 has no previous plan, env 1 has one
    out = pl.warm_init(z0, warm)
    assert torch.equal(out[0], z0[0]) and torch.equal(out[1, 3:], z0[1, 3:])
    assert not torch.equal(out[1, :3], z0[1, :3])
    # each warm candidate is sqrt(beta) * plan + sqrt(1 - beta) * noise for one beta in [0, 1]
    for w in range(3):
        basis = torch.stack([torch.full_like(z0[1, w], 5.0).flatten(), z0[1, w].flatten()], 1)
        a, c = torch.linalg.lstsq(basis, out[1, w].flatten()[:, None]).solution.flatten()
        assert torch.allclose(basis @ torch.stack([a, c]), out[1, w].flatten(), atol=1e-4)
        assert a >= 0 and c >= 0 and abs(a ** 2 + c ** 2 - 1) < 1e-3
    env = make_eval_env("cube-single-play-v0")
    obs, info = env.reset(seed=0, options=dict(task_id=1))
    agent.reset(info["goal"][None])
    for _ in range(2 * s):                                     # two plans: the second one is warm-started
        obs, *_ = env.step(agent.act(obs[None])[0])
    assert agent.plan_calls == 2 and agent.prev[0] is not None
    with pytest.raises(ValueError, match="warm_start needs whole planned transitions"):
        load_batch_agent(tiny_checkpoint[0], num_candidates=8, warm_start=3, act_steps=1)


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
                        "--out", str(out)])
    assert rc == 0
    res = json.loads(out.read_text())
    ep = res["per_task"]["3"]["episodes"][0]
    assert 1 <= ep["length"] <= 200 and isinstance(ep["success"], bool)
    # the reach / grasp rungs: closest effector-cube distance and steps in contact
    assert 0.0 <= ep["min_reach"] < 10.0 and 0 <= ep["contact_steps"] <= ep["length"]
    assert res["per_task"]["3"]["contact_rate"] == float(ep["contact_steps"] > 0)
    # where it ended: the plane and height parts of the final cube-goal distance
    assert abs(ep["final_xy_dist"] ** 2 + ep["final_height"] ** 2 - ep["final_dist"] ** 2) < 1e-6
    assert isinstance(ep["final_contact"], bool)
    assert res["overall_success"] == res["per_task"]["3"]["success_rate"]
    assert res["plan_calls"] > 0 and res["git_commit"] and res["config"]["name"] == "tiny"
    assert (tmp_path / "v" / "task3.mp4").exists()


def test_evaluate_rejects_bad_input(tiny_checkpoint, tmp_path):
    with pytest.raises(ValueError, match="unknown task ids"):
        evaluate(tiny_checkpoint[0], episodes=1, tasks=[9])
    assert evaluate_main(["--checkpoint", str(tmp_path / "none.pt"), "--out", str(tmp_path / "r.json")]) == 2


def test_a_stopped_evaluation_continues_where_it_stopped(tiny_checkpoint, tmp_path, monkeypatch, capsys):
    import pad_mini.evaluate as ev

    args = ["--checkpoint", str(tiny_checkpoint[0]), "--episodes", "1", "--tasks", "1", "2",
            "--num-candidates", "8", "--replan-every", "8", "--threads", "1"]
    assert evaluate_main(args + ["--out", str(tmp_path / "whole.json")]) == 0
    whole = json.loads((tmp_path / "whole.json").read_text())
    assert whole["resumed_tasks"] == [] and not (tmp_path / "whole.partial.json").exists()

    ran, real = [], ev.run_episodes

    def stop_at_task_2(agent, env_name, task, *a, **kw):
        ran.append(task)
        if task == 2 and len(ran) == 2:
            raise KeyboardInterrupt  # the run is killed during its second task
        return real(agent, env_name, task, *a, **kw)

    monkeypatch.setattr(ev, "run_episodes", stop_at_task_2)
    out = tmp_path / "res.json"
    with pytest.raises(KeyboardInterrupt):
        evaluate_main(args + ["--out", str(out)])
    assert not out.exists() and list(json.loads(ev.partial_path(out).read_text())["per_task"]) == ["1"]
    from pad_mini import analysis as an  # notebook 06's inventory names it as a stopped run, not a result
    stopped = tmp_path / "pad_cpu_cube-single-noisy-x.partial.json"  # named like a run's, as committed ones are
    stopped.write_bytes(ev.partial_path(out).read_bytes())
    monkeypatch.setattr(an, "RESULTS_DIR", tmp_path)
    inventory = an.results_inventory_md()
    assert inventory.startswith("**0 evaluation result(s)")
    assert f"`{stopped.name}`" in inventory.split("Stopped evaluations")[1]
    stopped.unlink()

    heads = iter(["at-start"])  # HEAD moves on during the run: the result names the code it loaded
    monkeypatch.setattr(ev, "git_commit", lambda: next(heads, "later"))
    assert evaluate_main(args + ["--out", str(out)]) == 0  # the same command again: only task 2 runs
    assert ran == [1, 2, 2]
    err = capsys.readouterr().err  # task 1 ran at the real HEAD, so the message names both commits
    assert "tasks 1 taken from" in err and "this one at at-start" in err
    res = json.loads(out.read_text())
    assert res["git_commit"] == "at-start" and res["resumed_tasks"] == [1]
    assert res["per_task"] == whole["per_task"]
    assert res["plan_calls"] == whole["plan_calls"] and res["env_steps"] == whole["env_steps"]
    assert not ev.partial_path(out).exists()  # its tasks are all in the result


def test_a_stopped_evaluation_refuses_other_settings_and_keeps_its_tasks(tiny_checkpoint, tmp_path):
    import pad_mini.evaluate as ev

    out = tmp_path / "res.json"
    args = ["--checkpoint", str(tiny_checkpoint[0]), "--episodes", "1", "--num-candidates", "8",
            "--replan-every", "8", "--threads", "1", "--out", str(out)]
    assert evaluate_main(args + ["--tasks", "3"]) == 0
    ev.partial_path(out).write_text(json.dumps(dict(json.loads(out.read_text()), key={})))
    with pytest.raises(ValueError, match="not the partial file"):  # a result where a partial belongs
        evaluate(tiny_checkpoint[0], episodes=1, tasks=[3], partial=ev.partial_path(out))
    # a partial of task 3 (seed 0), continued by a run of task 1 only: task 3 is kept, not lost
    agent = load_batch_agent(tiny_checkpoint[0], num_candidates=8, replan_every=8)
    key = ev.run_key(tiny_checkpoint[0], "cube-single-play-v0", 1, 0, ev.PROTOCOL_BATCH, agent.planner.cfg)
    res = json.loads(out.read_text())
    cost = dict(plan_calls=1, plan_time_s=0.1, wall_time_s=1.0, git_commit="abc")
    ev.partial_path(out).write_text(json.dumps(dict(key=key, command="c", per_task=res["per_task"],
                                                    cost={"3": cost}, videos={})))
    with pytest.raises(ValueError, match=r"seed: 0 there, 1 here.*rerun its command \(`c`\)"):
        evaluate(tiny_checkpoint[0], episodes=1, tasks=[1], seed=1, partial=ev.partial_path(out),
                 num_candidates=8, replan_every=8)
    assert evaluate_main(args + ["--tasks", "1"]) == 0
    assert list(json.loads(out.read_text())["per_task"]) == ["1"]
    assert sorted(json.loads(ev.partial_path(out).read_text())["per_task"]) == ["1", "3"]


def test_set_plan_settings_changes_only_the_plan(tiny_checkpoint, tmp_path):
    from pad_mini.checkpoint import load_raw, main as checkpoint_main, set_plan_settings

    src = tiny_checkpoint[0]
    before = src.read_bytes()
    dst = tmp_path / "t4.pt"
    assert checkpoint_main(["set-plan", str(src), "--out", str(dst), "--refine-steps", "4"]) == 0
    assert src.read_bytes() == before                             # the source is never touched
    a, b = load_raw(src), load_raw(dst)
    assert b["config"]["plan"]["refine_steps"] == 4 and a["config"]["plan"]["refine_steps"] != 4
    assert {k: v for k, v in b["config"].items() if k != "plan"} == {k: v for k, v in a["config"].items() if k != "plan"}
    for part in ("model", "idm"):
        assert all(torch.equal(a[part][k], b[part][k]) for k in a[part])
    assert load_batch_agent(dst).planner.cfg.refine_steps == 4    # the agent's default now
    with pytest.raises(ValueError, match="unknown plan settings"):
        set_plan_settings(src, dst, refine_step=4)
    with pytest.raises(ValueError, match="positive integer"):
        set_plan_settings(src, dst, refine_steps=0)
    assert load_raw(dst)["config"]["plan"]["refine_steps"] == 4  # a refused change keeps the file
    assert checkpoint_main(["set-plan", str(dst), "--out", str(dst), "--lambda-scale", "10"]) == 0
    assert load_batch_agent(dst).planner.cfg.lambda_scale == 10.0
    assert checkpoint_main(["set-plan", str(dst), "--out", str(dst), "--lambda-scale", "-1"]) == 2
    assert load_raw(dst)["config"]["plan"]["lambda_scale"] == 10.0
    assert checkpoint_main(["set-plan", str(tmp_path / "none.pt"), "--out", str(dst), "--top-k", "1"]) == 2


def test_average_weights_is_the_mean_of_sibling_runs_and_plans(tiny_checkpoint, small_dataset, tmp_path, capsys):
    from pad_mini.checkpoint import average_weights, load_raw, main as checkpoint_main
    from pad_mini.train import train

    src = tiny_checkpoint[0]
    before = src.read_bytes()
    cfg = preset("tiny")
    cfg = replace(cfg, train=replace(cfg.train, steps=320, lr=1e-3, idm_final_steps=5))
    other = tmp_path / "branch.pt"                                # a sibling: the same state, 20 more updates
    other.write_bytes(before)
    other.with_suffix(".log.jsonl").write_bytes(src.with_suffix(".log.jsonl").read_bytes())  # as branch_cpu.sh does
    train(cfg, small_dataset, other, progress=False, resume=True)
    soup = tmp_path / "soup.pt"
    assert checkpoint_main(["average", str(src), str(other), "--out", str(soup)]) == 0
    assert src.read_bytes() == before                             # the sources are never touched
    a, b, m = load_raw(src), load_raw(other), load_raw(soup)
    for part in ("model", "idm"):
        for k in a[part]:
            assert torch.allclose(m[part][k], (a[part][k] + b[part][k]) / 2)
    assert not torch.equal(a["model"]["eta_raw"], b["model"]["eta_raw"])   # the runs did differ
    assert [x["step"] for x in m["averaged_from"]] == [300, 320] and "optimizer" not in m
    # the shared history (up to the parent's last logged row) counted once, not twice
    assert a["wall_time_s"] - 5 < m["shared_wall_time_s"] <= a["wall_time_s"]
    assert m["wall_time_s"] == pytest.approx(a["wall_time_s"] + b["wall_time_s"] - m["shared_wall_time_s"])
    agent = load_batch_agent(soup)
    assert agent.planner.cfg == PaDConfig.from_dict(a["config"]).plan
    with pytest.raises(ValueError, match="no optimizer state to resume"):
        train(cfg, small_dataset, soup, progress=False, resume=True)
    with pytest.raises(FileExistsError, match="choose a new --out"):
        average_weights([src, other], soup)
    with pytest.raises(ValueError, match="at least two"):
        average_weights([src], tmp_path / "one.pt")
    wide = tmp_path / "wide.pt"                                   # another model config
    wcfg = preset("tiny")
    wcfg = replace(wcfg, model=replace(wcfg.model, width=wcfg.model.width * 2), train=replace(wcfg.train, steps=2))
    train(wcfg, small_dataset, wide, progress=False)
    capsys.readouterr()
    assert checkpoint_main(["average", str(src), str(wide), "--out", str(tmp_path / "bad.pt")]) == 2
    assert "another model config" in capsys.readouterr().err and not (tmp_path / "bad.pt").exists()


def test_strip_keeps_the_weights_and_drops_the_training_state(tiny_checkpoint, small_dataset, tmp_path, capsys):
    from pad_mini.checkpoint import TRAINING_STATE, load_raw, main as checkpoint_main
    from pad_mini.train import train

    src = tiny_checkpoint[0]
    before = src.read_bytes()
    dst = tmp_path / "weights.pt"
    assert checkpoint_main(["strip", str(src), "--out", str(dst)]) == 0
    assert src.read_bytes() == before                             # the source is never touched
    a, b = load_raw(src), load_raw(dst)
    assert not set(TRAINING_STATE) & set(b) and b["stripped_from"]["step"] == a["step"]
    assert dst.stat().st_size < src.stat().st_size
    for part in ("model", "idm"):
        assert all(torch.equal(a[part][k], b[part][k]) for k in a[part])
    assert load_batch_agent(dst).planner.cfg == PaDConfig.from_dict(a["config"]).plan
    cfg = preset("tiny")
    with pytest.raises(ValueError, match="weights-only copy"):
        train(replace(cfg, train=replace(cfg.train, steps=320)), small_dataset, dst, progress=False, resume=True)
    written = dst.read_bytes()
    capsys.readouterr()
    assert checkpoint_main(["strip", str(src), "--out", str(dst)]) == 2   # never overwrites
    assert "choose a new --out" in capsys.readouterr().err and dst.read_bytes() == written
    assert checkpoint_main(["strip", str(tmp_path / "none.pt"), "--out", str(tmp_path / "x.pt")]) == 2
    from pad_mini.train import finetune_idm                      # g fine-tunes from the copy, which stays a copy

    tuned = tmp_path / "weights-idm.pt"
    finetune_idm(dst, small_dataset, tuned, latents="encoded", steps=3, progress=False)
    t = load_raw(tuned)
    assert t["stripped_from"] == b["stripped_from"] and all(torch.equal(b["model"][k], t["model"][k]) for k in b["model"])
    assert dst.read_bytes() == written


@pytest.mark.skipif(not SHIPPED, reason="no shipped checkpoint in data/checkpoints yet")
@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_checkpoint_loads_and_plans(path):
    # the two shipped files stay small; a committed resume state (E32's, E35's) carries its optimizer
    shipped = path in [checkpoint_path(k) for k in KINDS]
    assert path.stat().st_size < (20e6 if shipped else 40e6)
    agent = Agent.from_checkpoint(path, num_candidates=32)
    from pad_mini.envs import make_eval_env

    env = make_eval_env("cube-single-play-v0")
    obs, info = env.reset(seed=0, options=dict(task_id=1))
    agent.reset(info["goal"])
    a = agent.act(obs)
    assert a.shape == (5,) and np.isfinite(a).all()
