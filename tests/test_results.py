import json
from pathlib import Path

import numpy as np
import pytest

from pad_mini.reproduce import paths
from pad_mini.results import fmt, mean_std, overall, recipe_reads


def protocol_read(success, eval_seed=0, episodes=20):
    """A result as evaluate writes it, as far as readers look: the protocol's 5 tasks x ``episodes``."""
    task = dict(episodes=[dict(seed=i, success=i < success * episodes) for i in range(episodes)])
    return dict(overall_success=success, episodes_per_task=episodes, tasks=[1, 2, 3, 4, 5], seed=eval_seed,
                per_task={str(k): task for k in range(1, 6)})


def write(root, dataset, seed, eval_seed, success, projector=True):
    p = paths(dataset, seed, eval_seed, root=root, projector=projector)["result"]
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(protocol_read(success, eval_seed)))


def test_recipe_reads_finds_only_the_existing_seeds_of_one_eval_seed(tmp_path):
    write(tmp_path, "play", 0, 0, 0.9)
    write(tmp_path, "play", 2, 0, 0.7)
    write(tmp_path, "play", 1, 1000, 0.1)                 # the selection set: not a reported read
    write(tmp_path, "play", 1, 0, 0.5, projector=False)   # the ablation: another recipe
    reads = recipe_reads("play", root=tmp_path)
    assert sorted(reads) == [0, 2]
    np.testing.assert_allclose(overall(reads), [90.0, 70.0])
    assert sorted(recipe_reads("play", eval_seed=1000, root=tmp_path)) == [1]
    assert sorted(recipe_reads("play", root=tmp_path, projector=False)) == [1]
    assert recipe_reads("noisy", root=tmp_path) == {}


def test_mean_std_is_the_sample_std_and_cells_say_how_many_seeds():
    m, s = mean_std([90.0, 70.0, 80.0])
    assert m == 80.0 and abs(s - 10.0) < 1e-12            # ddof=1: sqrt((100 + 100 + 0) / 2)
    assert np.isnan(mean_std([90.0])[1])
    assert fmt([90.0, 70.0, 80.0]) == "80.0 ± 10.0 (3 seeds)"
    assert fmt([89.0]) == "89 (1 seed)"
    assert fmt([]) == "–"


def test_the_shipped_read_is_the_seed_0_runs_eval_seed_0_read_and_both_are_tracked(tmp_path):
    from pad_mini.results import shipped_read

    assert shipped_read("noisy", root=tmp_path) == tmp_path / "results" / "cpu-noisy-seed0-evalseed0.json"
    data = Path(__file__).resolve().parents[1] / "data"
    for kind in ("play", "noisy"):                    # the README's table and notebook 06 read these
        assert shipped_read(kind, root=data).exists(), kind


def test_only_in_counts_disagreeing_episodes_and_failures_sort_by_end_state():
    from pad_mini.results import failures, only_in

    ep = lambda seed, ok, lift=0.0, hold=False: dict(seed=seed, success=ok, max_lift=lift, final_contact=hold)  # noqa: E731
    a = {"per_task": {"1": {"episodes": [ep(1, True), ep(2, False, 0.5, True), ep(3, False)]}}}
    b = {"per_task": {"1": {"episodes": [ep(1, False), ep(2, True), ep(3, False)]}}}
    assert only_in(a, b) == (1, 1)
    assert failures(a) == dict(failed=2, lifted=1, holding=1)
    c = {"per_task": {"1": {"episodes": [ep(9, True), ep(2, True), ep(3, True)]}}}
    with pytest.raises(ValueError, match="different episodes"):
        only_in(a, c)
