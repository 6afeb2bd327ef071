"""OGBench's goal sampling (``impls/utils/datasets.py``, ``GCDataset``) for the baselines.

A batch is B transitions (s, a, s') drawn uniformly from the rows that have a next state, each with
a **value goal** and an **actor goal**, each drawn as

    the current state          with probability p_cur
    a later state of the same episode    p_traj: geometric offset ~ Geom(1 - gamma), clipped to the
                                         episode's last transition (``geom_sample``), or uniform
                                         between t + 1 and that last transition
    a random dataset state               p_rand = 1 - p_cur - p_traj

and the reward of the value goal, ``success = (t == goal index)``, ``reward = success - 1`` (0 at
the goal, -1 elsewhere: ``gc_negative=True``), ``mask = 1 - success``.

The draws are those of OGBench's code, in its order, from a ``numpy.random.RandomState``: the legacy
generator OGBench draws from (``np.random.*``), so the same seed gives the same batches index for
index (checked against ``GCDataset`` itself; see the JAX comparison in the report of this port).
The dataset is OGBench's compact layout (``ogbench.utils.load_dataset(compact_dataset=True)``, as
``impls/utils/env_utils.py`` loads it and ``pad_mini.data.load`` returns it): every row, ``valids``
0 on each episode's last row, ``terminals`` 1 on its last two.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GoalMix:
    """Where a goal comes from: OGBench's ``*_p_curgoal``, ``*_p_trajgoal``, ``*_p_randomgoal``, ``*_geom_sample``."""

    p_cur: float
    p_traj: float
    p_rand: float
    geom: bool

    def __post_init__(self):
        if min(self.p_cur, self.p_traj, self.p_rand) < 0 or not np.isclose(self.p_cur + self.p_traj + self.p_rand, 1.0):
            raise ValueError(f"goal probabilities must be >= 0 and sum to 1, got {self.p_cur}, {self.p_traj}, {self.p_rand}")


def check_finite(name: str, x) -> None:
    """Refuse NaN or inf in ``x`` with one error naming the first few bad entries (index tuples)."""
    x = np.asarray(x)
    bad = np.argwhere(~np.isfinite(x))
    if len(bad):
        where = ", ".join(str(tuple(int(i) for i in b)) for b in bad[:5])
        raise ValueError(f"{name} has {len(bad)} non-finite entries (NaN or inf) at {where}"
                         f"{' ...' if len(bad) > 5 else ''}")


class GoalSampler:
    """``GCDataset.sample`` on a compact dataset dict (``observations``, ``actions``, ``terminals``, ``valids``)."""

    def __init__(self, dataset: dict, discount: float, seed: int):
        self.obs = np.asarray(dataset["observations"], np.float32)        # (N, S)
        self.act = np.asarray(dataset["actions"], np.float32)             # (N, A)
        self.size = len(self.obs)
        self.discount = discount
        (self.terminal_locs,) = np.nonzero(dataset["terminals"] > 0)      # datasets.py GCDataset.__post_init__
        (self.valid_idxs,) = np.nonzero(dataset["valids"] > 0)            # datasets.py Dataset.__init__
        if len(self.valid_idxs) == 0 or self.terminal_locs[-1] != self.size - 1:
            raise ValueError("the dataset has no transitions or does not end on an episode's last row")
        self.rng = np.random.RandomState(seed % 2**32)                    # main.py: np.random.seed(FLAGS.seed)

    def random_idxs(self, n: int) -> np.ndarray:
        """datasets.py ``Dataset.get_random_idxs``: uniform over the rows with a next state."""
        return self.valid_idxs[self.rng.randint(len(self.valid_idxs), size=n)]

    def goal_idxs(self, idxs: np.ndarray, mix: GoalMix) -> np.ndarray:
        """datasets.py ``GCDataset.sample_goals``, draw for draw."""
        B = len(idxs)
        random_goal_idxs = self.random_idxs(B)
        final_state_idxs = self.terminal_locs[np.searchsorted(self.terminal_locs, idxs)]   # the episode's last transition
        if mix.geom:
            offsets = self.rng.geometric(p=1 - self.discount, size=B)                       # in [1, inf)
            traj_goal_idxs = np.minimum(idxs + offsets, final_state_idxs)
        else:
            distances = self.rng.rand(B)                                                   # in [0, 1)
            traj_goal_idxs = np.round(np.minimum(idxs + 1, final_state_idxs) * distances
                                      + final_state_idxs * (1 - distances)).astype(int)
        if mix.p_cur == 1.0:
            return idxs
        goal_idxs = np.where(self.rng.rand(B) < mix.p_traj / (1.0 - mix.p_cur), traj_goal_idxs, random_goal_idxs)
        return np.where(self.rng.rand(B) < mix.p_cur, idxs, goal_idxs)

    def sample(self, batch_size: int, value: GoalMix, actor: GoalMix) -> dict:
        """datasets.py ``GCDataset.sample``: numpy arrays keyed as OGBench's batch (B rows each)."""
        idxs = self.random_idxs(batch_size)
        value_goal_idxs = self.goal_idxs(idxs, value)
        actor_goal_idxs = self.goal_idxs(idxs, actor)
        self.rng.rand()   # OGBench draws for image augmentation (p_aug = 0: never applied); kept for the same stream
        successes = (idxs == value_goal_idxs).astype(np.float32)
        return dict(observations=self.obs[idxs], actions=self.act[idxs],
                    next_observations=self.obs[np.minimum(idxs + 1, self.size - 1)],   # Dataset.get_subset
                    value_goals=self.obs[value_goal_idxs], actor_goals=self.obs[actor_goal_idxs],
                    masks=1.0 - successes, rewards=successes - 1.0,                    # gc_negative=True
                    idxs=idxs, value_goal_idxs=value_goal_idxs, actor_goal_idxs=actor_goal_idxs)

    def state(self):
        return self.rng.get_state()

    def set_state(self, state) -> None:
        self.rng.set_state(state)
