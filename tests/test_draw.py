"""The figures as drawing on arrays: smoothing, coverage, shared scales, lambda <-> env steps, intervals,
and the rule that the method never imports them."""
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import torch  # noqa: E402

from pad_mini import draw, draw_planning, draw_results  # noqa: E402
from pad_mini.config import preset  # noqa: E402


def test_smooth_is_a_centred_moving_average_that_skips_nans():
    y = np.array([0.0, 0.0, 3.0, 0.0, 0.0])
    np.testing.assert_allclose(draw_results.smooth(y, 3), [0, 1, 1, 1, 0])
    np.testing.assert_allclose(draw_results.smooth([1.0, np.nan, 3.0], 3), [1, 2, 3])
    np.testing.assert_array_equal(draw_results.smooth(y, 1), y)
    assert np.isnan(draw_results.smooth([np.nan, np.nan, np.nan], 3)).all()


def test_coverage_and_outside_fractions_count_cells_and_rows():
    obs = np.zeros((4, 28), np.float32)
    xy_m = np.array([[0.31, -0.29], [0.31, -0.29], [0.54, 0.29], [0.62, 0.0]])   # the last is outside the box
    obs[:, 19:21] = (xy_m - [0.425, 0.0]) * 10                                   # cube xy in observation units
    assert draw.coverage_fraction(obs, "cube", 2, draw.SAMPLING_BOX_XY_M) == 0.5  # two of the 2 x 2 cells
    assert draw.outside_fraction(obs, "cube") == 0.25


def test_pca2_projects_onto_the_top_two_principal_directions():
    rng = np.random.default_rng(0)
    z = rng.normal(size=(500, 6)) * [5.0, 2.0, 0.1, 0.1, 0.1, 0.1]       # variance along the first two axes
    pca = draw.PCA2(z)
    p = pca(z)
    assert p.shape == (500, 2) and np.allclose(p.mean(0), 0, atol=1e-9)
    assert pca.explained.sum() > 0.99 and pca.explained[0] > pca.explained[1]
    np.testing.assert_allclose(np.abs(pca.components[:, :2]), np.eye(2), atol=0.05)


class _Plan:  # the fields of planner.Plan that the landscape figures read
    def __init__(self, E, B, K, gen):
        self.lam = torch.rand(E, B, generator=gen)
        self.energy = torch.randn(E, B, generator=gen) * torch.arange(1, E + 1)[:, None]  # different spreads
        self.top_k = torch.topk(-self.energy, K).indices
        self.chosen = self.top_k[:, 0]


def test_landscape_sweep_is_a_grid_with_one_energy_scale():
    cfg = preset("cpu-play")
    fig = draw_planning.plot_landscape_sweep(_Plan(5, 32, 5, torch.Generator().manual_seed(0)), cfg,
                                             np.array([80, 60, 40, 20, 4]))
    axes = [ax for ax in fig.axes if ax.get_visible() and ax.get_title().endswith("to the goal")]
    assert len(axes) == 5 and len({ax.get_ylim() for ax in axes}) == 1          # shared energy axis
    assert fig.get_size_inches()[0] < 14                                        # a grid, not one long row


def test_lambda_and_steps_are_inverse():
    cfg = preset("cpu-play")
    mc, lam = cfg.model, np.linspace(0, 1, 11)
    np.testing.assert_allclose(draw_planning.steps_to_lambda(draw_planning.lambda_to_steps(lam, cfg), cfg), lam)
    assert draw_planning.lambda_to_steps(0, cfg) == mc.stride * mc.max_past       # Sec. 4.3: G = P_max at lambda 0
    assert draw_planning.lambda_to_steps(1, cfg) == mc.stride * mc.horizon


def test_wilson_interval_holds_the_rate():
    lo, hi = draw_results.wilson(17, 20)
    assert 0 <= lo < 0.85 < hi <= 1
    assert draw_results.wilson(20, 20)[1] == 1.0 and draw_results.wilson(0, 0) == (0.0, 1.0)


def test_the_method_imports_no_figure_module():
    """Training, planning, control and evaluation load none of draw*, lessons or figures."""
    code = ("import sys\n"
            "import pad_mini.agent, pad_mini.evaluate, pad_mini.planner, pad_mini.train, pad_mini.reproduce\n"
            "print(sorted(m for m in sys.modules if m.startswith(('pad_mini.draw', 'pad_mini.lessons', "
            "'pad_mini.figures'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "[]"
