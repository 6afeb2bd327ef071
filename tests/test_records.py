"""Records that cannot lie: results are never replaced by accident, resumed reads hold only their own
work, readers check a result is the read they expect, and bad input is refused before any work."""
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from pad_mini import Agent
from pad_mini.checkpoint import file_sha256, weights_sha256
from pad_mini.evaluate import evaluate, main as evaluate_main

REPO = Path(__file__).parents[1]
FAST = dict(num_candidates=8, replan_every=8, progress=False)   # a tiny read: seconds


def error_lines(capsys) -> list:
    return [l for l in capsys.readouterr().err.splitlines() if l.strip()]


def one_error_line(capsys) -> str:
    err = error_lines(capsys)
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


# -- evaluate: an existing result is kept ------------------------------------------------------
def test_evaluate_refuses_an_existing_out_without_overwrite(tiny_checkpoint, tmp_path, capsys):
    out = tmp_path / "cpu-play-seed0-evalseed0.json"
    out.write_text('{"overall_success": 0.8}')
    args = ["--checkpoint", str(tiny_checkpoint[0]), "--episodes", "1", "--tasks", "1", "--num-candidates", "8",
            "--replan-every", "8", "--workers", "1", "--out", str(out)]
    assert evaluate_main(args) == 2
    assert "exists: pass --overwrite to replace it" in one_error_line(capsys)
    assert out.read_text() == '{"overall_success": 0.8}'
    assert not out.with_name(out.name + ".partial.jsonl").exists()          # no batch ran


def test_overwrite_keeps_the_old_result_until_the_new_one_is_complete(tiny_checkpoint, tmp_path, monkeypatch):
    import pad_mini.evaluate as ev

    out = tmp_path / "result.json"
    out.write_text('{"overall_success": 0.8}')
    args = ["--checkpoint", str(tiny_checkpoint[0]), "--episodes", "1", "--tasks", "1", "2", "--num-candidates",
            "8", "--replan-every", "8", "--workers", "1", "--out", str(out), "--overwrite"]
    real, calls = ev._run_batch, []

    def killed_on_the_second_batch(job):
        calls.append(job["task"])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(job)

    monkeypatch.setattr(ev, "_run_batch", killed_on_the_second_batch)
    with pytest.raises(KeyboardInterrupt):
        evaluate_main(args)
    assert out.read_text() == '{"overall_success": 0.8}'                   # the old result, untouched
    monkeypatch.setattr(ev, "_run_batch", real)
    assert evaluate_main(args) == 0
    res = json.loads(out.read_text())
    assert res["episodes_per_task"] == 1 and res["resumed_batches"] == 1 and sorted(res["per_task"]) == ["1", "2"]


# -- evaluate: a resumed read holds only its own work --------------------------------------------
def test_the_resume_key_holds_the_episodes_and_tasks(tiny_checkpoint, tmp_path, capsys):
    """Interrupted at 1 episode per task and run again with 2, a read starts over: it records the
    episodes it says it ran (the key used to leave out the episode count)."""
    partial = tmp_path / "res.json.partial.jsonl"
    kw = dict(FAST, tasks=[1], n_envs=2, workers=1, partial=partial)
    evaluate(tiny_checkpoint[0], episodes=1, **kw)
    capsys.readouterr()
    two = evaluate(tiny_checkpoint[0], episodes=2, **kw)
    assert two["resumed_batches"] == 0 and "starting over" in capsys.readouterr().err
    assert two["episodes_per_task"] == 2 and len(two["per_task"]["1"]["episodes"]) == 2
    other_tasks = evaluate(tiny_checkpoint[0], episodes=2, **dict(kw, tasks=[1, 2]))
    assert other_tasks["resumed_batches"] == 0
    assert evaluate(tiny_checkpoint[0], episodes=2, **kw)["resumed_batches"] == 1      # the same read resumes


def test_recorded_workers_are_those_that_ran(tiny_checkpoint, monkeypatch, capsys):
    import pad_mini.evaluate as ev

    monkeypatch.setattr(ev, "usable_cores", lambda: 1)
    res = evaluate(tiny_checkpoint[0], episodes=1, tasks=[1, 2], workers=16, **FAST)
    assert res["workers"] == 1 and res["torch_threads"] == 1
    monkeypatch.setattr(ev, "usable_cores", lambda: 16)
    assert evaluate(tiny_checkpoint[0], episodes=1, tasks=[3], workers=16, **FAST)["workers"] == 1   # one batch


def test_results_record_the_weights_they_read(tiny_checkpoint, tmp_path):
    """A shipped file (weights only, another plan setting) has another file hash and the same weights."""
    import torch

    from pad_mini.checkpoint import load_raw
    from pad_mini.results import same_weights

    ck = load_raw(tiny_checkpoint[0])
    shipped = tmp_path / "shipped.pt"
    torch.save({k: v for k, v in ck.items() if k not in ("optimizer", "idm_optimizer", "rng")}, shipped)
    assert file_sha256(shipped) != file_sha256(tiny_checkpoint[0])
    assert weights_sha256(load_raw(shipped)) == weights_sha256(ck)
    res = evaluate(tiny_checkpoint[0], episodes=1, tasks=[1], **FAST)
    assert res["weights_sha256"] == weights_sha256(ck)
    assert same_weights(res, tiny_checkpoint[0]) and same_weights(res, shipped)
    other = dict(ck, model={k: v + 1 for k, v in ck["model"].items()})
    torch.save(other, tmp_path / "other.pt")
    assert not same_weights(res, tmp_path / "other.pt")


# -- output paths and arguments are checked before any work --------------------------------------
@pytest.fixture
def a_file(tmp_path):
    f = tmp_path / "README.md"
    f.write_text("keep")
    return f


def test_evaluate_checks_its_paths_before_any_batch(tiny_checkpoint, a_file, tmp_path, capsys):
    ck = str(tiny_checkpoint[0])
    assert evaluate_main(["--checkpoint", ck, "--out", str(a_file / "x.json")]) == 2
    assert f"lies inside {a_file}, which is a file, not a folder" in one_error_line(capsys)
    assert evaluate_main(["--checkpoint", ck, "--out", str(tmp_path)]) == 2
    assert "is a folder: give a file name" in one_error_line(capsys)
    assert evaluate_main(["--checkpoint", ck, "--out", str(tmp_path / "r.json"), "--video-dir", str(a_file)]) == 2
    assert "--video-dir" in one_error_line(capsys) and a_file.read_text() == "keep"
    assert not list(tmp_path.glob("r.json*"))


@pytest.mark.parametrize("flags, says", [
    (["--seed", "-1"], "--seed must be an integer in [0, 2**63), got -1"),
    (["--out", "FILE/x.npz"], "which is a file, not a folder"),
])
def test_data_generate_checks_seed_and_out_before_generating(flags, says, a_file, tmp_path, capsys):
    args = ["generate", "--dataset", "cube-single-play-v0", "--episodes", "1", "--rows", "2",
            "--out", str(tmp_path / "d" / "cube-single-play-v0.npz")]
    from pad_mini.data import main as data_main

    flags = [f.replace("FILE", str(a_file)) for f in flags]
    assert data_main(args + flags) == 2
    assert says in one_error_line(capsys)
    assert not (tmp_path / "d").exists() and a_file.read_text() == "keep"


def test_train_checks_its_out_before_loading_anything(small_dataset, a_file, capsys):
    from pad_mini.train_cli import main as train_main

    assert train_main(["--dataset", str(small_dataset), "--preset", "tiny", "--out", str(a_file / "x.pt")]) == 2
    err = one_error_line(capsys)
    assert "which is a file, not a folder" in err and "File exists" not in err


def test_figures_check_task_data_and_out_before_drawing(tmp_path, a_file, capsys):
    from pad_mini.figures import main as figures_main

    out = tmp_path / "figures"
    assert figures_main(["--data", str(tmp_path), "--out", str(out), "--task", "9"]) == 2
    assert "--task 9 is not a cube-single task: choose one of [1, 2, 3, 4, 5]" in one_error_line(capsys)
    assert figures_main(["--data", str(tmp_path / "none"), "--out", str(out)]) == 2
    assert "--data" in one_error_line(capsys)
    assert figures_main(["--data", str(tmp_path), "--out", str(a_file / "f")]) == 2
    assert "which is a file" in one_error_line(capsys)
    assert not out.exists()


def test_reproduce_checks_the_eval_seed_before_any_stage(tmp_path, capsys, monkeypatch):
    from pad_mini.reproduce import main as reproduce_main

    monkeypatch.chdir(tmp_path)
    assert reproduce_main(["--dataset", "play", "--eval-seed", "-1"]) == 2
    assert "--eval-seed must be in [0, 2**63)" in one_error_line(capsys)
    assert not (tmp_path / "data").exists()


# -- readers check that a result is the read they expect ----------------------------------------
def read(success=0.5, episodes=20, tasks=(1, 2, 3, 4, 5), seed=0, **extra):
    task = dict(success_rate=success, episodes=[dict(seed=i, success=i < success * episodes, length=100)
                                                for i in range(episodes)],
                mean_length_success=100.0, lengths_success=[100] * round(success * episodes))
    return dict(overall_success=success, episodes_per_task=episodes, tasks=list(tasks), seed=seed,
                per_task={str(k): task for k in tasks}, mean_length_success=100.0, env="cube-single-play-v0",
                **extra)


def test_read_problems_name_each_difference(tiny_checkpoint):
    from pad_mini.results import read_problems

    assert read_problems(read()) == []
    assert read_problems(read(episodes=1)) == ["1 episodes per task, not 20"]
    assert read_problems(read(tasks=[1])) == ["tasks [1], not [1, 2, 3, 4, 5]"]
    assert read_problems(read(seed=1000), seed=0) == ["eval seed 1000, not 0"]
    lying = read()
    lying["episodes_per_task"] = 3                          # says 3, records 20
    assert "it records" in " ".join(read_problems(lying, episodes=3))
    other = read(checkpoint_sha256="0" * 16)
    assert "another file with other weights" in read_problems(other, checkpoint=tiny_checkpoint[0])[0]
    same = read(checkpoint_sha256=file_sha256(tiny_checkpoint[0]))
    assert read_problems(same, checkpoint=tiny_checkpoint[0]) == []


def test_recipe_reads_leave_out_a_read_that_is_not_the_protocol(tmp_path):
    from pad_mini.reproduce import paths
    from pad_mini.results import recipe_reads

    for seed, res in ((0, read(0.8)), (1, read(0.0, episodes=1))):          # seed 1: the tiny read of the issue
        p = paths("play", seed, 0, root=tmp_path)["result"]
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(res))
    with pytest.warns(UserWarning, match=r"cpu-play-seed1-evalseed0.json is left out: 1 episodes per task, not 20"):
        reads = recipe_reads("play", root=tmp_path)
    assert sorted(reads) == [0]


def test_figures_leave_out_a_shipped_read_that_is_not_the_protocol(tmp_path, capsys):
    from pad_mini.figures import main as figures_main

    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "cpu-play-seed0-evalseed0.json").write_text(json.dumps(read(0.0, episodes=1)))
    (tmp_path / "results" / "cpu-noisy-seed0-evalseed0.json").write_text(json.dumps(read(0.5)))
    assert figures_main(["--data", str(tmp_path), "--out", str(tmp_path / "f"), "--no-rollout"]) == 0
    out = capsys.readouterr().out
    assert "left out" in out and "cpu-play-seed0-evalseed0.json: 1 episodes per task, not 20" in out
    assert "wrote" in out and (tmp_path / "f" / "success_per_task.png").exists()    # noisy's read alone


def test_reproduce_refuses_an_existing_read_that_is_not_its_own_before_any_stage(tmp_path, capsys, monkeypatch):
    from pad_mini.reproduce import main as reproduce_main, paths

    monkeypatch.chdir(tmp_path)
    p = paths("play", 0, 0)
    p["result"].parent.mkdir(parents=True)
    p["result"].write_text(json.dumps(read(0.0, episodes=1)))
    assert reproduce_main(["--dataset", "play", "--seed", "0"]) == 2
    err = one_error_line(capsys)
    assert "exists but is not this stage's read (1 episodes per task, not 20" in err and "move it away" in err
    assert not p["dataset"].exists() and not p["checkpoint"].exists()


# -- the tracked results are what they say ------------------------------------------------------
def tracked(pattern: str) -> list:
    out = subprocess.run(["git", "ls-files", pattern], cwd=REPO, capture_output=True, text=True).stdout.split()
    return [REPO / p for p in out]


TRACKED_RESULTS = [p for p in tracked("data/results/*.json") if "per_task" in json.loads(p.read_text())]


@pytest.mark.skipif(not TRACKED_RESULTS, reason="no tracked results (not a git checkout)")
def test_tracked_results_match_their_checkpoints_and_episode_counts():
    """Every tracked protocol read records the episodes it says, on the tasks it says; one read on a
    tracked checkpoint holds that file's weights; reads naming the same untracked run agree on its hash."""
    from pad_mini.results import read_problems, same_weights

    shas: dict = {}
    for p in TRACKED_RESULTS:
        res = json.loads(p.read_text())
        episodes = 1 if p.name.startswith("videos_") else 20          # videos film one episode per task
        assert read_problems(res, episodes=episodes) == [], p.name
        ckpt = REPO / res["checkpoint"]
        if ckpt.exists():
            assert same_weights(res, ckpt), f"{p.name} was read on other weights than {res['checkpoint']}"
        else:
            shas.setdefault(res["checkpoint"], set()).add(res["checkpoint_sha256"])
    assert {k: v for k, v in shas.items() if len(v) > 1} == {}


@pytest.mark.skipif(not TRACKED_RESULTS, reason="no tracked results (not a git checkout)")
def test_the_reads_the_readme_and_notebooks_use_are_all_there_and_checked(recwarn):
    from pad_mini.results import recipe_reads

    for dataset in ("play", "noisy"):
        assert sorted(recipe_reads(dataset, root=REPO / "data")) == [0, 1, 2], dataset
    assert sorted(recipe_reads("noisy", root=REPO / "data", projector=False)) == [0]
    assert not [w for w in recwarn if "left out" in str(w.message)]


# -- non-finite input is named as input ----------------------------------------------------------
@pytest.fixture(scope="module")
def nan_dataset(small_dataset, tmp_path_factory):
    with np.load(small_dataset) as f:
        arrays = dict(f)
    arrays["observations"][7, 3] = np.nan
    arrays["actions"][12, 0] = np.inf
    path = tmp_path_factory.mktemp("nan") / "cube-single-play-v0.npz"
    np.savez(path, **arrays)
    return path


def test_data_info_and_load_report_a_nan_dataset(nan_dataset, capsys):
    from pad_mini.data import load, main as data_main

    assert data_main(["info", str(nan_dataset)]) == 2
    assert "observations has 1 non-finite entries (NaN or inf) at (7, 3)" in one_error_line(capsys)
    with pytest.raises(ValueError, match=r"observations has 1 non-finite"):
        load(nan_dataset)


def test_training_on_a_nan_dataset_names_the_dataset(nan_dataset, tmp_path, capsys):
    from pad_mini.train_cli import main as train_main

    out = tmp_path / "run.pt"
    assert train_main(["--dataset", str(nan_dataset), "--preset", "tiny", "--out", str(out)]) == 2
    err = one_error_line(capsys)
    assert str(nan_dataset) in err and "non-finite entries" in err and "grad_z" not in err
    assert not out.exists() and not out.with_suffix(".log.jsonl").exists()


def test_generate_refuses_to_write_non_finite_arrays(tmp_path, capsys, monkeypatch):
    import pad_mini.data as data_mod

    def blown_up(kind, episodes, seed, first_episode=0, workers=1, rows=1001, **kw):
        arrays = {k: np.zeros((episodes * rows, *shape), dtype) for k, (shape, dtype) in data_mod.SCHEMA.items()}
        arrays["observations"][1, 2] = np.nan
        return arrays, data_mod.EpisodeStats()

    monkeypatch.setattr(data_mod, "generate", blown_up)
    out = tmp_path / "cube-single-play-v0.npz"
    assert data_mod.main(["generate", "--dataset", "cube-single-play-v0", "--episodes", "1", "--rows", "3",
                          "--out", str(out)]) == 2
    assert "observations has 1 non-finite entries (NaN or inf) at (1, 2)" in one_error_line(capsys)
    assert not out.exists()


def test_agents_refuse_nan_observations_and_goals(tiny_checkpoint):
    from pad_mini.agent import load_batch_agent

    agent = Agent.from_checkpoint(tiny_checkpoint[0], num_candidates=4, top_k=2)
    goal = np.zeros(28)
    goal[20] = np.nan
    with pytest.raises(ValueError, match=r"goal has 1 non-finite entries \(NaN or inf\) at \(20,\)"):
        agent.reset(goal)
    agent.reset(np.zeros(28))
    obs = np.zeros(28)
    obs[5] = np.inf
    with pytest.raises(ValueError, match=r"obs has 1 non-finite entries \(NaN or inf\) at \(5,\)"):
        agent.act(obs)
    batch = load_batch_agent(tiny_checkpoint[0], num_candidates=4, top_k=2)
    with pytest.raises(ValueError, match=r"goals has 1 non-finite"):
        batch.reset(goal[None])
    batch.reset(np.zeros((2, 28)))
    obs = np.zeros((2, 28))
    obs[1, 5] = np.nan
    with pytest.raises(ValueError, match=r"obs has 1 non-finite entries \(NaN or inf\) at \(1, 5\)"):
        batch.act(obs)
    assert batch.act(obs, active=np.array([True, False])).shape == (2, 5)   # a finished env's state is not read


# -- errors that say what was wrong --------------------------------------------------------------
def test_a_cuda_device_without_a_gpu_is_named(tiny_checkpoint, monkeypatch):
    import torch

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 0)
    with pytest.raises(ValueError, match=r"device 'cuda' was asked for, but torch sees 0 CUDA GPU\(s\) here"):
        Agent.from_checkpoint(tiny_checkpoint[0], device="cuda")
    with pytest.raises(ValueError, match="is not a torch device"):
        Agent.from_checkpoint(tiny_checkpoint[0], device="gpu0")


def test_numpy_integers_are_plan_settings_and_stored_as_int(tiny_checkpoint):
    from pad_mini.config import PlanConfig

    cfg = PlanConfig(num_candidates=np.int64(8), top_k=np.int32(2))
    assert cfg.num_candidates == 8 and type(cfg.num_candidates) is int and type(cfg.top_k) is int
    with pytest.raises(ValueError, match="must be a positive integer"):
        PlanConfig(num_candidates=8.0)
    with pytest.raises(ValueError, match="must be a positive integer"):
        PlanConfig(replan_every=True)
    agent = Agent.from_checkpoint(tiny_checkpoint[0], num_candidates=np.int64(8), top_k=np.int64(2))
    assert agent.planner.cfg.num_candidates == 8


def test_seeds_past_2_63_are_refused_by_name(tiny_checkpoint):
    with pytest.raises(ValueError, match=r"seed must be an integer in \[0, 2\*\*63\), got 18446744073709551616"):
        Agent.from_checkpoint(tiny_checkpoint[0], seed=2**64)
    with pytest.raises(ValueError, match=r"seed must be an integer in \[0, 2\*\*63\)"):
        evaluate(tiny_checkpoint[0], episodes=1, tasks=[1], seed=-1, **FAST)


def test_threads_above_the_cores_warn(capsys):
    from pad_mini.checks import warn_threads
    from pad_mini.cores import usable_cores

    warn_threads(usable_cores())
    assert capsys.readouterr().err == ""
    warn_threads(usable_cores() + 62)
    err = error_lines(capsys)
    assert len(err) == 1 and err[0].startswith(f"warning: --threads {usable_cores() + 62} is more than the")


def test_replan_every_longer_than_the_plan_is_refused(tiny_checkpoint):
    with pytest.raises(ValueError, match=r"replan_every=9 is more than the plan's H=8 latents"):
        Agent.from_checkpoint(tiny_checkpoint[0], replan_every=9)
    agent = Agent.from_checkpoint(tiny_checkpoint[0], num_candidates=4, top_k=2, replan_every=8)
    agent.reset(np.zeros(28))
    agent.act(np.zeros(28))
    assert agent.last_plan.actions.shape[1] == 8 * 2           # N * s actions, as recorded
