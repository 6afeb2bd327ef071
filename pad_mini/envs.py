"""OGBench cube-single environments: evaluation (task mode) and data collection.

The first env made chooses the headless GL backend (``rendering.py``), because ``MUJOCO_GL``
must be set before mujoco is imported; importing this module does nothing else.
"""
from __future__ import annotations

import warnings

import numpy as np

from .layout import ACTION_DIM, DATASETS, OBS_LAYOUT
from .rendering import setup_headless_gl


def _ogbench():
    """ogbench (and through it mujoco and gymnasium), imported after the GL backend is chosen."""
    setup_headless_gl()
    import ogbench
    import ogbench.manipspace  # noqa: F401  (registers cube-single-v0)

    # gymnasium warns on every Box OGBench builds (float64 bounds cast to float32): harmless.
    warnings.filterwarnings("ignore", message=".*precision lowered by casting.*")
    return ogbench


def make_eval_env(name: str = "cube-single-play-v0", render: bool = False, size: int = 200):
    """The evaluation env, as OGBench asks: ``make_env_and_datasets(name, env_only=True)``.

    Task mode, 200-step limit, ``terminate_at_goal=True``. With ``render=True``
    ``env.render()`` returns an RGB frame and ``reset`` adds ``info['goal_rendered']``.
    """
    if name not in DATASETS:
        raise ValueError(f"unknown dataset/env name {name!r}; expected one of {DATASETS}")
    kw = dict(render_mode="rgb_array", width=size, height=size) if render else {}
    env = _ogbench().make_env_and_datasets(name, env_only=True, **kw)
    _seed_goal_steps(env)
    return env


def _seed_goal_steps(env) -> None:
    """Make ``env.reset(seed=s)`` reproducible, goal included.

    In task mode OGBench settles the goal scene with two ``action_space.sample()``
    steps, and its ``action_space`` is a new, unseeded Box at every access: the
    goal's arm pose differed between two resets with the same seed. We give the
    env one Box, reseeded by every seeded reset.
    """
    import gymnasium

    base = env.unwrapped
    space = gymnasium.spaces.Box(low=-1.0, high=1.0, shape=(ACTION_DIM,), dtype=np.float32)

    class SeededGoalSteps(type(base)):
        @property
        def action_space(self):
            return space

        def reset(self, *args, **kwargs):
            if kwargs.get("seed") is not None:
                space.seed(int(kwargs["seed"]))
            return super().reset(*args, **kwargs)

    SeededGoalSteps.__name__ = type(base).__name__
    base.__class__ = SeededGoalSteps


def make_collection_env(episode_rows: int = 1001):
    """The data-collection env of OGBench's ``generate_manipspace.py``."""
    _ogbench()
    import gymnasium

    return gymnasium.make("cube-single-v0", terminate_at_goal=False, mode="data_collection",
                          max_episode_steps=episode_rows)


def cube_xyz(obs: np.ndarray) -> np.ndarray:
    """Cube position in observation units, ``(..., 3)``."""
    return obs[..., OBS_LAYOUT["cube_xyz"]]


def effector_xyz(obs: np.ndarray) -> np.ndarray:
    """Effector position in observation units, ``(..., 3)``."""
    return obs[..., OBS_LAYOUT["effector_xyz"]]
