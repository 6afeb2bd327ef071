import numpy as np

from pad_mini.envs import make_eval_env
from pad_mini.rendering import is_blank, setup_headless_gl
from pad_mini.video import read_mp4, side_by_side, write_mp4


def test_headless_backend_chosen():
    assert setup_headless_gl() in ("egl", "osmesa", "glfw")


def test_cube_single_frame_renders_not_blank():
    env = make_eval_env("cube-single-play-v0", render=True, size=96)
    ob, info = env.reset(seed=0, options=dict(task_id=1, render_goal=True))
    assert ob.shape == (28,) and info["goal"].shape == (28,)
    frame = env.render()
    assert frame.shape == (96, 96, 3) and frame.dtype == np.uint8
    assert not is_blank(frame)
    assert not is_blank(info["goal_rendered"])
    env.close()


def test_video_roundtrip(tmp_path):
    env = make_eval_env("cube-single-play-v0", render=True, size=64)
    _, info = env.reset(seed=1, options=dict(task_id=2, render_goal=True))
    frames = []
    for _ in range(7):
        env.step(np.zeros(5))
        frames.append(side_by_side(info["goal_rendered"], env.render()))
    path = write_mp4(tmp_path / "v.mp4", frames)
    back = read_mp4(path)
    assert back.shape[0] == 7 and back.shape[1:3] == (64, 128)


def test_unknown_env_name_is_a_clear_error():
    import pytest

    with pytest.raises(ValueError, match="expected one of"):
        make_eval_env("cube-double-play-v0")


def test_same_seed_same_goal():
    """OGBench settles the goal with unseeded random steps; make_eval_env makes them seeded."""
    goals = []
    for _ in range(2):
        env = make_eval_env("cube-single-play-v0")
        _, info = env.reset(seed=5, options=dict(task_id=4))
        goals.append(info["goal"])
    np.testing.assert_array_equal(goals[0], goals[1])
