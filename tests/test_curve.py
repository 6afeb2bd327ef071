"""The learning-curve harness: its offline signals and its scene restore are real."""
import math

import numpy as np

from pad_mini import data
from pad_mini.agent import load_batch_agent
from pad_mini.curve import offline_metrics, pick_scenes, run_scenes


def test_offline_metrics_are_finite_and_in_range(tiny_checkpoint, small_dataset):
    m = offline_metrics(tiny_checkpoint[0], small_dataset, n=64)
    assert all(math.isfinite(v) for v in m.values())
    assert 0 <= m["rank_true_below_mismatched"] <= 1 and m["copy_error"] > 0


def test_scene_restore_reproduces_the_dataset_state(small_dataset):
    import mujoco

    from pad_mini.envs import make_collection_env

    ds = data.load(small_dataset)
    with np.load(small_dataset) as f:
        qpos, qvel = f["qpos"][123], f["qvel"][123]
    env = make_collection_env()
    env.reset(seed=0)
    u = env.unwrapped
    u._data.qpos[:], u._data.qvel[:] = qpos, qvel
    mujoco.mj_forward(u._model, u._data)
    mujoco.mj_rnePostConstraint(u._model, u._data)
    # the 28-d observation is rebuilt from the restored simulator state (to 1 mm: the effector
    # reading lags the joints by a substep in the recorded data)
    # reading lags the joints by a substep in the recorded data); gripper contact (dim 18) is a
    # force that depends on the actuator command, which qpos/qvel do not hold: it settles in a step
    keep = np.r_[0:18, 19:28]
    np.testing.assert_allclose(u.compute_observation()[keep], ds["observations"][123][keep], atol=1e-2)


def test_subgoal_scenes_run(tiny_checkpoint, small_dataset):
    ds = data.load(small_dataset)
    ds["path"] = str(small_dataset)
    rows = pick_scenes(ds, 20, 2)
    obs = ds["observations"]
    assert (np.linalg.norm(obs[rows + 20, 19:22] - obs[rows, 19:22], axis=1) > 0.4).all()
    r = run_scenes(load_batch_agent(tiny_checkpoint[0], num_candidates=8), ds, rows, 20)
    assert 0 <= r["reached"] <= 1 and r["effector_distance_ratio"] > 0


def test_success_against_training_time_reads_only_full_protocol_results(tmp_path, monkeypatch):
    """The README's success-vs-time figure: full-protocol results only, ordered by training time."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    from pad_mini import analysis as an

    def result(name, minutes, success, episodes=20, idm=None):
        train = {"steps": 8000} if idm is None else {"steps": 8000, "idm_latents": idm}
        (tmp_path / f"{name}.json").write_text(json.dumps(dict(
            episodes_per_task=episodes, seed=0, tasks=[1, 2, 3, 4, 5], overall_success=success,
            train_wall_time_s=60 * minutes, config={"train": train})))

    result("pad_cpu_cube-single-play-16k", 120, 0.3)
    result("pad_cpu_cube-single-play-8k", 60, 0.05)
    result("pad_cpu_cube-single-play", 123, 0.4, idm="refined")        # the shipped copy: not twice
    result("pad_cpu_cube-single-play-16k-idmref", 123, 0.4, idm="refined")
    result("pad_cpu_cube-single-play-lever", 120, 0.9, episodes=4)   # not the protocol: left out
    monkeypatch.setattr(an, "RESULTS_DIR", tmp_path)
    runs = an.protocol_runs("play")
    assert [r["name"] for r in runs] == ["pad_cpu_cube-single-play-8k", "pad_cpu_cube-single-play-16k",
                                         "pad_cpu_cube-single-play-16k-idmref"]
    assert [r["idm"] for r in runs] == ["encoded", "encoded", "refined"]
    assert an.protocol_runs("noisy") == []
    ax = an.plot_success_vs_training_time()
    assert len(ax.lines) >= 2 and ax.get_xlabel().startswith("training wall time")
    # a lever branch (logs/branch_cpu.sh) is a point of its own, not a vertex of the cycle line
    result("pad_cpu_cube-single-play-16k-lowlr", 121, 0.35)
    assert [r["name"] for r in an.protocol_runs("play")][-2] == "pad_cpu_cube-single-play-16k-lowlr"
    ax = an.plot_success_vs_training_time()
    branch = [l for l in ax.lines if "lever branch 'lowlr'" in l.get_label()]
    assert len(branch) == 1 and list(branch[0].get_ydata()) == [35.0]
    assert all(len(l.get_xdata()) == 2 for l in ax.lines if l.get_label() == "ours, play, g on encoded latents")
    # the branch's next cycle joins its line; a replicate of a cycle (another seed) is a branch of its own
    result("pad_cpu_cube-single-play-24k-lowlr2", 170, 0.45)
    result("pad_cpu_cube-single-play-16k-lowlr-seed1", 122, 0.25)
    assert an.branch_of("pad_cpu_cube-single-play-24k-lowlr2") == "lowlr"
    assert an.branch_of("pad_cpu_cube-single-noisy-24k-lowlr16") == "lowlr16"         # from 16K: its own branch
    assert an.branch_of("pad_cpu_cube-single-noisy-32k-lowlr16-2") == "lowlr16"
    assert an.branch_of("pad_cpu_cube-single-noisy-44k-first24") == "first24"
    ax = an.plot_success_vs_training_time()
    branch = {l.get_label(): list(l.get_ydata()) for l in ax.lines if "lever branch" in l.get_label()}
    # labelled by the tag its first run's command gave it ("..." when later cycles join it)
    assert branch == {"ours, play, lever branch 'lowlr' ...": [35.0, 45.0],
                      "ours, play, lever branch 'lowlr-seed1'": [25.0]}
    # the shipped file planned with T=4 (trained with T=2): a marker of its own, in no branch or line
    result("pad_cpu_cube-single-play-T4", 123, 0.5, idm="refined")
    res = json.loads((tmp_path / "pad_cpu_cube-single-play-T4.json").read_text())
    res["planner"] = {"refine_steps": 4}
    res["config"]["train"]["refine_steps"] = 2
    (tmp_path / "pad_cpu_cube-single-play-T4.json").write_text(json.dumps(res))
    ax = an.plot_success_vs_training_time()
    stars = {l.get_label(): list(l.get_ydata()) for l in ax.lines if "at inference" in l.get_label()}
    assert stars == {"ours, play, T=4 at inference": [50.0]}
    assert not any(50.0 in list(l.get_ydata()) for l in ax.lines if "at inference" not in l.get_label())
    # warm-started candidates (`--warm-start`): a marker of their own, not a T=8 point
    result("pad_cpu_cube-single-play-warm32", 123, 0.2, idm="refined")
    res = json.loads((tmp_path / "pad_cpu_cube-single-play-warm32.json").read_text())
    res["planner"] = {"refine_steps": 8, "warm_start": 32}
    (tmp_path / "pad_cpu_cube-single-play-warm32.json").write_text(json.dumps(res))
    ax = an.plot_success_vs_training_time()
    warm = {l.get_label(): list(l.get_ydata()) for l in ax.lines if "warm" in l.get_label()}
    assert warm == {"ours, play, warm starts (W=32)": [20.0]}
    assert not any(20.0 in list(l.get_ydata()) for l in ax.lines if "warm" not in l.get_label())
