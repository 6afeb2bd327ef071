"""Regenerate and load OGBench cube-single datasets.

Generation follows OGBench's ``data_gen_scripts/generate_manipspace.py``:
the ``data_collection`` env, 1001-row episodes, the same scripted oracles and
noise, a new target whenever the oracle is done, ``episodes // 10``
validation episodes in ``<name>-val.npz``, the same keys, shapes and dtypes.
Unlike OGBench's script it is reproducible: every episode is seeded from
``(seed, episode index)``, so the arrays do not depend on ``--workers`` (they
do depend on the kind of CPU: the simulation's floating point differs, so
compare splits by ``fingerprint``).

CLI::

    python -m pad_mini.data generate --dataset cube-single-play-v0 --episodes 1000 \\
        --seed 0 --out data/datasets/cube-single-play-v0.npz --workers 2
    python -m pad_mini.data info data/datasets/cube-single-play-v0.npz   # rows, episodes, fingerprint
"""
from __future__ import annotations

import argparse
import hashlib
import multiprocessing as mp
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .checks import check_out_file, check_seed
from .cores import stop_workers_on_sigterm
from .seeding import derive_seed

EPISODE_ROWS = 1001
# key -> (trailing shape, dtype) of OGBench's cube-single files.
SCHEMA = {
    "observations": ((28,), np.float32),
    "actions": ((5,), np.float32),
    "terminals": ((), np.bool_),
    "qpos": ((21,), np.float32),
    "qvel": ((20,), np.float32),
}
KINDS = {"cube-single-play-v0": "play", "cube-single-noisy-v0": "noisy"}


@dataclass
class EpisodeStats:
    subtasks: int = 0   # oracle targets finished (``oracle.done``)
    successes: int = 0  # of those, how many had the cube within 4 cm of the target


def generate_episode(env, kind: str, seed: int, rows: int = EPISODE_ROWS):
    """Roll out one data-collection episode with OGBench's oracle for ``kind``.

    Returns ``(arrays, EpisodeStats)`` with ``arrays`` keyed as ``SCHEMA``.
    """
    from ogbench.manipspace.oracles.markov.cube_markov import CubeMarkovOracle
    from ogbench.manipspace.oracles.plan.cube_plan import CubePlanOracle

    np.random.seed(seed)  # the oracles draw from numpy's global RNG
    rng = np.random.default_rng(seed + 1)  # our own draws: xi, random actions, action noise
    if kind == "play":
        oracle = CubePlanOracle(env=env, noise=0.1, noise_smoothing=0.5)
        p_random, xi = 0.0, 0.0
    elif kind == "noisy":
        oracle = CubeMarkovOracle(env=env, min_norm=0.4)
        p_random, xi = 0.1, rng.uniform(0.0, 0.1)  # per-episode noise level
    else:
        raise ValueError(f"kind must be 'play' or 'noisy', got {kind!r}")

    out = {k: np.zeros((rows, *shape), dtype) for k, (shape, dtype) in SCHEMA.items()}
    stats = EpisodeStats()
    ob, info = env.reset(seed=seed)
    oracle.reset(ob, info)
    for t in range(rows):
        if rng.random() < p_random:
            action = rng.uniform(-1.0, 1.0, size=5)
        else:
            action = np.asarray(oracle.select_action(ob, info), dtype=np.float64)
            if kind == "noisy":
                action = action + rng.normal(0.0, [xi, xi, xi, 3 * xi, 10 * xi])
        action = np.clip(action, -1.0, 1.0)
        next_ob, _, terminated, truncated, info = env.step(action)
        out["observations"][t] = ob
        out["actions"][t] = action
        out["terminals"][t] = t == rows - 1
        out["qpos"][t] = info["prev_qpos"]
        out["qvel"][t] = info["prev_qvel"]
        ob = next_ob
        if oracle.done:
            stats.subtasks += 1
            stats.successes += int(info["success"])
            ob, info = env.unwrapped.set_new_target(return_info=True, p_stack=0.0)
            oracle.reset(ob, info)
    return out, stats


_ENVS: dict = {}  # rows -> this process's collection env, reused across chunks


def _collection_env(rows: int):
    """This process's data-collection env for ``rows``-step episodes; every episode reseeds it."""
    from .envs import make_collection_env

    if rows not in _ENVS:
        _ENVS[rows] = make_collection_env(rows)
    return _ENVS[rows]


def _close_envs() -> None:
    while _ENVS:
        _ENVS.popitem()[1].close()


def _worker(job):
    """Generate a chunk of episodes ``(kind, seed, first, count, rows)`` in this process."""
    kind, seed, first, count, rows = job
    env = _collection_env(rows)
    parts, total = [], EpisodeStats()
    for ep in range(first, first + count):
        arrays, st = generate_episode(env, kind, derive_seed(seed, ep), rows)
        parts.append(arrays)
        total.subtasks += st.subtasks
        total.successes += st.successes
    return {k: np.concatenate([p[k] for p in parts]) for k in SCHEMA}, total


BLAS_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _single_threaded_pool(workers: int):
    """A spawn pool whose workers each use one BLAS/OpenMP thread: one env per core, and no worker
    starts a thread pool of its own (measured: no change in speed on 2 cores, README "Performance").
    Spawned children read these variables at start."""
    saved = {k: os.environ.get(k) for k in BLAS_THREAD_VARS}
    os.environ.update({k: "1" for k in BLAS_THREAD_VARS})
    try:
        return mp.get_context("spawn").Pool(workers)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def generate(kind: str, episodes: int, seed: int, first_episode: int = 0, workers: int = 1,
             rows: int = EPISODE_ROWS, chunk: int = 5, progress: bool = True):
    """Generate ``episodes`` episodes (indices ``first_episode ...``); return ``(arrays, stats)``."""
    from tqdm.auto import tqdm

    jobs = [(kind, seed, s, min(chunk, first_episode + episodes - s), rows)
            for s in range(first_episode, first_episode + episodes, chunk)]
    parts, total = [], EpisodeStats()
    bar = tqdm(total=episodes * rows, unit="row", desc=f"{kind} data", disable=not progress)
    if workers <= 1:
        results = map(_worker, jobs)
        pool = None
    else:
        pool = _single_threaded_pool(workers)
        results = pool.imap(_worker, jobs)  # ordered: the file does not depend on workers
    try:
        for (arrays, st), job in zip(results, jobs):
            parts.append(arrays)
            total.subtasks += st.subtasks
            total.successes += st.successes
            bar.update(job[3] * rows)
    except BaseException:
        if pool is not None:
            pool.terminate()  # interrupted: the workers stop now, not after their queued jobs
        raise
    finally:
        bar.close()
        if pool is not None:
            pool.close()  # the workers' envs go with them
            pool.join()
        else:
            _close_envs()
    return {k: np.concatenate([p[k] for p in parts]) for k in SCHEMA}, total


def save_npz(path: Path, arrays: dict, force: bool = False) -> None:
    """``np.savez_compressed`` to a temporary file, then rename; never overwrite without ``force``."""
    path = Path(path)
    if path.exists() and not force:
        raise FileExistsError(f"{path} exists; pass --force to overwrite it")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, path)


def val_path(path: Path) -> Path:
    """``data/x.npz`` -> ``data/x-val.npz`` (OGBench's naming)."""
    path = Path(path)
    return path.with_name(path.stem + "-val" + path.suffix)


def generate_command(path, dataset: str | None = None) -> str:
    """The exact command that regenerates ``path``."""
    p = Path(path)
    name = dataset or p.stem.removesuffix("-val")
    return (f"python -m pad_mini.data generate --dataset {name} --episodes 1000 --seed 0 "
            f"--out {p.with_name(name + '.npz')} --workers 2")


def check_arrays_finite(arrays: dict, where) -> None:
    """Refuse NaN or inf in a dataset's observations or actions, naming the (row, dim) entries."""
    from .gcdataset import check_finite

    for key in ("observations", "actions"):
        check_finite(f"{where}: {key}", arrays[key])


def validate_file(path) -> None:
    """Check keys, trailing shapes, row counts and finite values; raise ``ValueError`` naming what is wrong."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(
            f"dataset {path} not found. Generate it with:\n  {generate_command(path)}\n"
            "or download the official file (it loads with the same call).")
    try:
        f = np.load(path)
    except (ValueError, OSError, EOFError) as e:
        raise ValueError(f"{path} is not a dataset file ({type(e).__name__}): pass a .npz written by "
                         "`python -m pad_mini.data generate` or an official OGBench file") from None
    if not isinstance(f, np.lib.npyio.NpzFile):
        raise ValueError(f"{path} holds one array, not a dataset (.npz with keys observations, actions, terminals)")
    with f:
        for key in ("observations", "actions", "terminals"):
            shape = SCHEMA[key][0]
            if key not in f.files:
                raise ValueError(f"{path}: missing key {key!r} (expected shape (N, {', '.join(map(str, shape))})"
                                 f"{'' if shape else ' of bools'}); keys present: {f.files}")
            arr = f[key]
            if arr.shape[1:] != shape:
                raise ValueError(f"{path}: key {key!r} has shape {arr.shape}, expected (N{''.join(', ' + str(s) for s in shape)}) "
                                 f"for cube-single; is this a dataset of another environment?")
        n = len(f["observations"])
        for key in ("actions", "terminals"):
            if len(f[key]) != n:
                raise ValueError(f"{path}: key {key!r} has {len(f[key])} rows, 'observations' has {n}")
        check_arrays_finite(f, path)


def load(path, compact: bool = True) -> dict:
    """Load a cube-single dataset (regenerated or official) through ``ogbench.utils.load_dataset``.

    ``compact=True`` keeps every row and adds ``valids`` (0 on each episode's
    last row), which is what trajectory windows need.
    """
    from ogbench.utils import load_dataset

    validate_file(path)
    return load_dataset(str(path), compact_dataset=compact, add_info=False)


def fingerprint(dataset: dict) -> str:
    """16 hex digits of a SHA-256 over a loaded dataset's observations and actions: two files with
    the same fingerprint hold the same transitions. The oracles' rollouts differ in floating point
    between kinds of CPU, so one ``generate`` command can write another split on another machine."""
    h = hashlib.sha256()
    for key in ("observations", "actions"):
        h.update(np.ascontiguousarray(dataset[key], dtype=np.float32).tobytes())
    return h.hexdigest()[:16]


def episode_bounds(dataset: dict) -> np.ndarray:
    """``(E, 2)`` start/end (exclusive) row of each episode of a compact dataset."""
    if "valids" in dataset:
        last = np.flatnonzero(dataset["valids"] == 0)  # the original terminal rows
    else:
        last = np.flatnonzero(dataset["terminals"] > 0)
    ends = last + 1
    starts = np.concatenate([[0], ends[:-1]])
    return np.stack([starts, ends], axis=1)


def summary(arrays: dict, stats: EpisodeStats | None = None) -> dict:
    """Rows, episodes and (if known) the oracle's subtask success rate."""
    out = {"rows": int(len(arrays["observations"])), "episodes": int(arrays["terminals"].sum())}
    if stats is not None:
        out["oracle_subtasks"] = stats.subtasks
        out["oracle_success_rate"] = stats.successes / max(stats.subtasks, 1)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pad_mini.data", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("generate", help="regenerate a dataset with OGBench's oracles")
    g.add_argument("--dataset", required=True, choices=sorted(KINDS))
    g.add_argument("--episodes", type=int, default=1000, help="training episodes (validation: episodes // 10)")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--first-episode", type=int, default=0,
                   help="index of the first episode (episode i is seeded derive_seed(seed, i)); "
                        "data/held_out/ starts at 1000000, beyond any training file's episodes")
    g.add_argument("--val-episodes", type=int, default=None,
                   help="episodes of the validation split after the training ones (default episodes // 10; 0: none)")
    g.add_argument("--out", required=True, type=Path)
    g.add_argument("--workers", type=int, default=1)
    g.add_argument("--rows", type=int, default=EPISODE_ROWS, help="rows per episode (OGBench: 1001)")
    g.add_argument("--force", action="store_true", help="overwrite existing files")
    i = sub.add_parser("info", help="rows, episodes and fingerprint of a dataset file")
    i.add_argument("path", type=Path)
    args = ap.parse_args(argv)
    stop_workers_on_sigterm()
    if args.cmd == "info":
        try:
            ds = load(args.path)
        except (FileNotFoundError, ValueError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        print(f"{args.path}: {len(ds['observations'])} rows, {len(episode_bounds(ds))} episodes, "
              f"fingerprint {fingerprint(ds)}")
        return 0

    out, val = args.out, val_path(args.out)
    kind = KINDS[args.dataset]
    n_val = args.episodes // 10 if args.val_episodes is None else args.val_episodes
    try:
        for flag, value, low in (("--episodes", args.episodes, 1), ("--workers", args.workers, 1), ("--rows", args.rows, 2),
                                 ("--first-episode", args.first_episode, 0), ("--val-episodes", n_val, 0)):
            if value < low:
                raise ValueError(f"{flag} must be at least {low}, got {value}")
        for p in (out, val) if n_val else (out,):
            check_out_file(p)
            if p.exists() and not args.force:
                raise ValueError(f"{p} exists; pass --force to overwrite it")
        check_seed(args.seed)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    t0 = time.time()
    first = args.first_episode
    valid, st_val = (generate(kind, n_val, args.seed, first + args.episodes, args.workers, args.rows)
                     if n_val else (None, None))
    train, st = generate(kind, args.episodes, args.seed, first, args.workers, args.rows)
    try:
        for arrays, p in ((train, out), (valid, val)):
            if arrays is not None:
                check_arrays_finite(arrays, f"the generated {p.name}")   # a simulation that blew up
    except ValueError as e:
        print(f"error: {e}; nothing was written", file=sys.stderr)
        return 2
    save_npz(out, train, args.force)
    if valid is not None:
        save_npz(val, valid, args.force)
    dt = time.time() - t0
    s = summary(train, st)
    print(f"wrote {out}: {s['rows']} rows, {s['episodes']} episodes, oracle success "
          f"{s['oracle_success_rate']:.3f} over {s['oracle_subtasks']} subtasks"
          + f", fingerprint {fingerprint(load(out))}"
          + (f"; {val}: {len(valid['observations'])} rows" if valid is not None else "")
          + f"; {dt:.0f} s ({(len(train['observations']) + (0 if valid is None else len(valid['observations']))) / dt:.0f} rows/s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
