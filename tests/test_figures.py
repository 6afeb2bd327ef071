"""The figures module: its lambda <-> steps conversion, its intervals, and `make figures` from a data folder."""
import json

import numpy as np
import pytest

from pad_mini import figures as fg
from pad_mini.config import preset


def test_lambda_and_steps_are_inverse():
    cfg = preset("cpu-play").model
    lam = np.linspace(0, 1, 11)
    np.testing.assert_allclose(fg.steps_to_lambda(fg.lambda_to_steps(lam, cfg), cfg), lam)
    assert fg.lambda_to_steps(0, cfg) == cfg.stride * cfg.goal_lo                  # Sec. 4.3: G = G_lo at lambda 0
    assert fg.lambda_to_steps(1, cfg) == cfg.stride * cfg.horizon


def test_wilson_interval_holds_the_rate():
    lo, hi = fg.wilson(17, 20)
    assert 0 <= lo < 0.85 < hi <= 1
    assert fg.wilson(20, 20)[1] == 1.0 and fg.wilson(0, 0) == (0.0, 1.0)


def test_make_figures_reads_only_the_data_folder_it_is_given(tmp_path):
    episodes = [dict(success=True, length=80), dict(success=False, length=200)]
    task = dict(success_rate=0.5, mean_length_success=80.0, lengths_success=[80], episodes=episodes)
    result = dict(env="cube-single-play-v0", overall_success=0.5, mean_length_success=80.0,
                  per_task={str(k): task for k in range(1, 6)})
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "cpu-play-seed0-evalseed0.json").write_text(json.dumps(result))
    (tmp_path / "checkpoints").mkdir()
    log = [dict(phase="pad", step=s, loss_step1=0.1, loss_step2=0.09, loss_identity=0.3, eta=2.5, energy_gap=0.1)
           for s in (50, 100)]
    (tmp_path / "checkpoints" / "pad_cpu_cube-single-play.log.jsonl").write_text("\n".join(map(json.dumps, log)))
    out = tmp_path / "figures"
    assert fg.main(["--data", str(tmp_path), "--out", str(out), "--no-rollout"]) == 0
    assert sorted(p.name for p in out.glob("*.png")) == ["episode_lengths.png", "pad_loop.png",   # the loop reads no file
                                                         "success_per_task.png", "training_curves.png"]


def test_lambda_against_steps_left_is_a_rank_correlation_over_successful_episodes():
    """Two successes whose chosen lambda falls as the goal nears, one failure that is ignored."""
    ep = lambda lams, ok=True: dict(success=ok, length=8 * len(lams),  # noqa: E731
                                    lambda_chosen=[[8 * i, l] for i, l in enumerate(lams)])
    res = {"per_task": {"1": {"episodes": [ep([0.9, 0.6, 0.4, 0.1]), ep([0.8, 0.7, 0.2]),
                                           ep([0.1, 0.5, 0.9], ok=False)]}}}
    st = fg.lambda_vs_steps_left(res)
    assert st["pairs"] == 7 and st["episodes"] == 2 and st["episodes_positive"] == 2 and st["rho"] > 0.8
    assert np.array_equal(np.sort(st["left"])[:2], [8, 8])     # the last call of each: 8 steps left
    with pytest.raises(ValueError, match="no lambda traces"):
        fg.lambda_vs_steps_left({"per_task": {"1": {"episodes": [dict(success=True, length=5)]}}})
