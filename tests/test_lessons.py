"""What the notebooks set up and run: filmed cases, plans made physical, lambda against the steps left."""
import json

import numpy as np
import pytest

from pad_mini import lessons


def test_filmed_cases_pick_a_success_and_a_failure_and_name_the_end_state(tmp_path):
    ep = lambda ok, lift, hold: dict(success=ok, length=61 if ok else 200, final_dist=0.3 if ok else 1.2,  # noqa: E731
                                     max_lift=lift, final_contact=hold)
    per_task = {"1": {"episodes": [ep(False, 0.0, False)]}, "2": {"episodes": [ep(True, 2.0, True)]},
                "3": {"episodes": [ep(False, 2.0, True)]}}
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "videos_play.json").write_text(json.dumps({"per_task": per_task}))
    cases = lessons.filmed_cases(tmp_path)                         # no noisy description: play only
    assert [(c["kind"], c["task"], c["success"]) for c in cases] == [("play", 2, True), ("play", 1, False)]
    assert cases[0]["end"] is None and cases[1]["end"] == "never lifted the cube, not holding it at the end"
    assert cases[1]["final_cm"] == 12.0 and cases[1]["path"] == tmp_path / "videos" / "play" / "task1.mp4"


def test_plan_to_states_picks_the_nearest_latent_outside_the_excluded_rows():
    z_data = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0]], np.float32)
    obs = np.arange(3 * 28, dtype=np.float32).reshape(3, 28)
    out = lessons.plan_to_states(np.array([[0.9, 0.1], [4.0, 4.0]]), z_data, obs)
    assert out["index"].tolist() == [1, 2] and np.array_equal(out["obs"], obs[[1, 2]])
    np.testing.assert_allclose(out["dist"], [np.hypot(0.1, 0.1), np.hypot(1, 1)], rtol=1e-5)
    assert lessons.plan_to_states(np.array([[0.9, 0.1]]), z_data, obs, exclude=(1, 2))["index"].tolist() == [0]


def test_past_window_is_the_strided_past_inside_its_episode():
    obs = np.arange(20, dtype=np.float32)[:, None]                  # row i holds i
    assert lessons.past_window(obs, 10, 3, 4)[:, 0].tolist() == [1, 4, 7, 10]
    assert lessons.past_window(obs, 10, 3, 4, first_row=5)[:, 0].tolist() == [7, 10]


def test_lambda_against_steps_left_is_a_rank_correlation_over_successful_episodes():
    """Two successes whose chosen lambda falls as the goal nears, one failure that is ignored."""
    ep = lambda lams, ok=True: dict(success=ok, length=8 * len(lams),  # noqa: E731
                                    lambda_chosen=[[8 * i, l] for i, l in enumerate(lams)])
    res = {"per_task": {"1": {"episodes": [ep([0.9, 0.6, 0.4, 0.1]), ep([0.8, 0.7, 0.2]),
                                           ep([0.1, 0.5, 0.9], ok=False)]}}}
    st = lessons.lambda_vs_steps_left(res)
    assert st["pairs"] == 7 and st["episodes"] == 2 and st["episodes_positive"] == 2 and st["rho"] > 0.8
    assert np.array_equal(np.sort(st["left"])[:2], [8, 8])     # the last call of each: 8 steps left
    with pytest.raises(ValueError, match="no lambda traces"):
        lessons.lambda_vs_steps_left({"per_task": {"1": {"episodes": [dict(success=True, length=5)]}}})
