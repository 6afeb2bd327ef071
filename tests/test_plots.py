"""The notebooks' plotting helpers: smoothing, coverage, and figures that share their scales."""
import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import torch  # noqa: E402

from pad_mini import figures as fg  # noqa: E402
from pad_mini import plots  # noqa: E402
from pad_mini.config import preset  # noqa: E402


def test_smooth_is_a_centred_moving_average_that_skips_nans():
    y = np.array([0.0, 0.0, 3.0, 0.0, 0.0])
    np.testing.assert_allclose(plots.smooth(y, 3), [0, 1, 1, 1, 0])
    np.testing.assert_allclose(plots.smooth([1.0, np.nan, 3.0], 3), [1, 2, 3])
    np.testing.assert_array_equal(plots.smooth(y, 1), y)
    assert np.isnan(plots.smooth([np.nan, np.nan, np.nan], 3)).all()


def test_coverage_and_outside_fractions_count_cells_and_rows():
    obs = np.zeros((4, 28), np.float32)
    xy_m = np.array([[0.31, -0.29], [0.31, -0.29], [0.54, 0.29], [0.62, 0.0]])   # the last is outside the box
    obs[:, 19:21] = (xy_m - [0.425, 0.0]) * 10                                   # cube xy in observation units
    assert plots.coverage_fraction(obs, "cube", 2, plots.SAMPLING_BOX_XY_M) == 0.5  # two of the 2 x 2 cells
    assert plots.outside_fraction(obs, "cube") == 0.25


class _Plan:  # the fields of planner.Plan that the landscape figures read
    def __init__(self, E, B, K, gen):
        self.lam = torch.rand(E, B, generator=gen)
        self.energy = torch.randn(E, B, generator=gen) * torch.arange(1, E + 1)[:, None]  # different spreads
        self.top_k = torch.topk(-self.energy, K).indices
        self.chosen = self.top_k[:, 0]


def test_landscape_sweep_is_a_grid_with_one_energy_scale():
    cfg = preset("cpu-play")
    fig = fg.plot_landscape_sweep(_Plan(5, 32, 5, torch.Generator().manual_seed(0)), cfg, np.array([80, 60, 40, 20, 4]))
    axes = [ax for ax in fig.axes if ax.get_visible() and ax.get_title().endswith("to the goal")]
    assert len(axes) == 5 and len({ax.get_ylim() for ax in axes}) == 1          # shared energy axis
    assert fig.get_size_inches()[0] < 14                                        # a grid, not one long row


def test_filmed_cases_pick_a_success_and_a_failure_and_name_the_end_state(tmp_path):
    import json

    ep = lambda ok, lift, hold: dict(success=ok, length=61 if ok else 200, final_dist=0.3 if ok else 1.2,  # noqa: E731
                                     max_lift=lift, final_contact=hold)
    per_task = {"1": {"episodes": [ep(False, 0.0, False)]}, "2": {"episodes": [ep(True, 2.0, True)]},
                "3": {"episodes": [ep(False, 2.0, True)]}}
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "videos_play.json").write_text(json.dumps({"per_task": per_task}))
    cases = fg.filmed_cases(tmp_path)                              # no noisy description: play only
    assert [(c["kind"], c["task"], c["success"]) for c in cases] == [("play", 2, True), ("play", 1, False)]
    assert cases[0]["end"] is None and cases[1]["end"] == "never lifted the cube, not holding it at the end"
    assert cases[1]["final_cm"] == 12.0 and cases[1]["path"] == tmp_path / "videos" / "play" / "task1.mp4"


def test_plan_to_states_picks_the_nearest_latent_outside_the_excluded_rows():
    z_data = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0]], np.float32)
    obs = np.arange(3 * 28, dtype=np.float32).reshape(3, 28)
    out = fg.plan_to_states(np.array([[0.9, 0.1], [4.0, 4.0]]), z_data, obs)
    assert out["index"].tolist() == [1, 2] and np.array_equal(out["obs"], obs[[1, 2]])
    np.testing.assert_allclose(out["dist"], [np.hypot(0.1, 0.1), np.hypot(1, 1)], rtol=1e-5)
    assert fg.plan_to_states(np.array([[0.9, 0.1]]), z_data, obs, exclude=(1, 2))["index"].tolist() == [0]
