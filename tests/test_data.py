import numpy as np
import pytest

from pad_mini import data


@pytest.fixture(scope="module")
def play():
    return data.generate("play", episodes=2, seed=3, rows=300, progress=False)


def test_keys_shapes_dtypes_terminals(play):
    arrays, _ = play
    for key, (shape, dtype) in data.SCHEMA.items():
        assert arrays[key].shape == (600, *shape), key
        assert arrays[key].dtype == dtype, key
    assert arrays["terminals"].sum() == 2
    assert arrays["terminals"][299] and arrays["terminals"][599]
    assert np.all(np.abs(arrays["actions"]) <= 1.0)


def test_same_seed_same_arrays_whatever_the_workers(play):
    arrays, _ = play
    again, _ = data.generate("play", episodes=2, seed=3, rows=300, workers=2, chunk=1, progress=False)
    for k in arrays:
        np.testing.assert_array_equal(arrays[k], again[k])
    reused, _ = data.generate("play", episodes=2, seed=3, rows=300, chunk=1, progress=False)
    for k in arrays:                                  # one env reused across chunks: same arrays
        np.testing.assert_array_equal(arrays[k], reused[k])
    assert not data._ENVS                             # and closed at the end
    other, _ = data.generate("play", episodes=1, seed=4, rows=300, progress=False)
    assert not np.array_equal(other["observations"], arrays["observations"][:300])


def test_play_oracle_moves_the_cube_to_its_targets(play):
    arrays, stats = play
    assert stats.subtasks >= 4
    assert stats.successes / stats.subtasks >= 0.8  # OGBench's oracles succeed on nearly every subtask
    cube = arrays["observations"][:, 19:22]
    assert np.ptp(cube[:, :2], axis=0).max() > 0.5  # the cube really travelled (> 5 cm)


def test_noisy_has_random_actions_and_is_deterministic():
    a, st = data.generate("noisy", episodes=1, seed=0, rows=300, progress=False)
    b, _ = data.generate("noisy", episodes=1, seed=0, rows=300, progress=False)
    np.testing.assert_array_equal(a["actions"], b["actions"])
    assert st.subtasks >= 1


def test_cli_writes_train_and_val_atomically_and_never_overwrites(tmp_path, capsys):
    out = tmp_path / "cube-single-noisy-v0.npz"
    args = ["generate", "--dataset", "cube-single-noisy-v0", "--episodes", "10", "--rows", "30",
            "--out", str(out)]
    assert data.main(args) == 0
    val = data.val_path(out)
    assert out.exists() and val.exists()
    before = out.read_bytes()
    assert data.main(args) == 2  # exists: refused, untouched
    assert "--force" in capsys.readouterr().err
    assert out.read_bytes() == before
    ds = data.load(out)  # through ogbench.utils.load_dataset
    assert ds["observations"].shape == (300, 28) and "valids" in ds
    assert len(data.load(val)["observations"]) == 30
    assert data.episode_bounds(ds).shape == (10, 2)


def test_fingerprint_names_the_transitions_and_the_cli_prints_it(tmp_path, capsys):
    """Same seed, same fingerprint; another seed (another split) or one changed action, another."""
    fp = {}
    for name, seed in (("a", 0), ("b", 0), ("c", 1)):
        out = tmp_path / name / "cube-single-noisy-v0.npz"
        assert data.main(["generate", "--dataset", "cube-single-noisy-v0", "--episodes", "3", "--rows", "30",
                          "--seed", str(seed), "--out", str(out)]) == 0
        wrote = capsys.readouterr().out
        fp[name] = data.fingerprint(data.load(out))
        assert f"fingerprint {fp[name]}" in wrote               # generate's line says it...
        assert data.main(["info", str(out)]) == 0
        assert f"90 rows, 3 episodes, fingerprint {fp[name]}" in capsys.readouterr().out   # ...and info
    assert fp["a"] == fp["b"] != fp["c"] and len(fp["a"]) == 16
    ds = data.load(tmp_path / "a" / "cube-single-noisy-v0.npz")
    ds["actions"][5, 0] += 1e-3
    assert data.fingerprint(ds) != fp["a"]
    assert data.main(["info", str(tmp_path / "none.npz")]) == 2
    assert "not found" in capsys.readouterr().err


def test_bad_files_give_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="python -m pad_mini.data generate"):
        data.load(tmp_path / "cube-single-play-v0.npz")
    np.savez(tmp_path / "nokey.npz", observations=np.zeros((5, 28), np.float32), terminals=np.zeros(5))
    with pytest.raises(ValueError, match="missing key 'actions'"):
        data.load(tmp_path / "nokey.npz")
    np.savez(tmp_path / "dims.npz", observations=np.zeros((5, 40), np.float32),
             actions=np.zeros((5, 5), np.float32), terminals=np.zeros(5))
    with pytest.raises(ValueError, match=r"'observations' has shape \(5, 40\), expected \(N, 28\)"):
        data.load(tmp_path / "dims.npz")


def test_generator_workers_run_one_blas_thread_each(monkeypatch):
    """Each spawned worker simulates one env on one core: its BLAS/OpenMP pools get one thread;
    the parent's own settings are left as they were."""
    import os

    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    pool = data._single_threaded_pool(1)
    try:
        seen = [pool.apply(os.getenv, (k,)) for k in data.BLAS_THREAD_VARS]
    finally:
        pool.close()
        pool.join()
    assert seen == ["1"] * len(data.BLAS_THREAD_VARS)
    assert os.environ["OMP_NUM_THREADS"] == "2" and "OPENBLAS_NUM_THREADS" not in os.environ


def test_cli_first_episode_and_no_validation_split(tmp_path, capsys):
    out = tmp_path / "cube-single-play-v0.npz"
    args = ["generate", "--dataset", "cube-single-play-v0", "--episodes", "1", "--rows", "30",
            "--first-episode", "7", "--val-episodes", "0", "--out", str(out)]
    assert data.main(args) == 0
    assert not data.val_path(out).exists()
    expected, _ = data.generate("play", 1, 0, first_episode=7, rows=30, progress=False)
    with np.load(out) as f:
        np.testing.assert_array_equal(f["observations"], expected["observations"])
    assert data.main(args[:-2] + ["--first-episode", "-1", "--out", str(tmp_path / "x.npz")]) == 2
    assert "--first-episode must be at least 0" in capsys.readouterr().err
