"""The shipped held-out episodes (data/held_out/) come from seeds no training file uses."""
import numpy as np
import pytest

from pad_mini import data, heldout

DATASETS = sorted(data.KINDS)


@pytest.fixture(scope="module")
def env():
    e = data._collection_env(data.EPISODE_ROWS)  # the env `generate` rolls episodes out in
    yield e
    data._close_envs()


@pytest.fixture(scope="module")
def training_first_states(env):
    """(1100, S) the first state of every training and validation episode `generate --seed 0` makes."""
    return np.stack([env.reset(seed=s)[0] for s in sorted(heldout.training_seeds())]).astype(np.float32)


def test_seed_ranges_are_disjoint():
    held = heldout.episode_seeds()
    assert len(set(held)) == heldout.EPISODES
    assert not set(held) & heldout.training_seeds()
    assert heldout.FIRST_EPISODE >= heldout.TRAINING_EPISODES.stop


@pytest.mark.parametrize("dataset", DATASETS)
def test_each_episode_starts_where_its_seed_says_and_nowhere_training_starts(dataset, env, training_first_states):
    ds = heldout.load(dataset)
    bounds = data.episode_bounds(ds)
    assert len(bounds) == heldout.EPISODES
    assert np.all(bounds[:, 1] - bounds[:, 0] == data.EPISODE_ROWS)
    firsts = ds["observations"][bounds[:, 0]]                                    # (20, S)
    for first, seed in zip(firsts, heldout.episode_seeds()):
        np.testing.assert_allclose(first, env.reset(seed=seed)[0], atol=1e-5)  # made from its stated seed
    dist = np.abs(firsts[:, None] - training_first_states[None]).max(-1)        # (20, 1100)
    assert dist.min() > 1e-3, "a held-out episode starts in a training episode's first state"


def test_loading_fewer_episodes_and_bad_requests():
    ds = heldout.load("cube-single-noisy-v0", episodes=3)
    assert len(data.episode_bounds(ds)) == 3 and len(ds["observations"]) == 3 * data.EPISODE_ROWS
    assert ds["valids"][-1] == 0
    states = heldout.states("cube-single-play-v0", 2)
    assert states.obs.shape == (2 * data.EPISODE_ROWS, 28) and "held-out" in states.source
    with pytest.raises(ValueError, match="between 1 and 20"):
        heldout.load("cube-single-play-v0", episodes=21)
    with pytest.raises(ValueError, match="unknown dataset"):
        heldout.path("cube-double-play-v0")


def test_missing_files_name_the_command(tmp_path):
    with pytest.raises(FileNotFoundError, match="--first-episode 1000000"):
        heldout.load("cube-single-play-v0", root=tmp_path)


def test_what_notebook_01_says_about_coverage_holds_on_the_shipped_episodes():
    from pad_mini import draw

    obs = {k: heldout.load(f"cube-single-{k}-v0")["observations"] for k in ("play", "noisy")}
    box = {k: draw.coverage_fraction(o, "cube", 20, draw.SAMPLING_BOX_XY_M) for k, o in obs.items()}
    panel = {k: draw.coverage_fraction(o, "cube") for k, o in obs.items()}
    assert min(box.values()) > 0.9                                      # nearly every cell of the box
    assert max(panel.values()) < 2 / 3                                  # fewer than two thirds of the panel
    assert draw.outside_fraction(obs["noisy"]) > draw.outside_fraction(obs["play"])  # noisy spills further
