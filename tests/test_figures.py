"""`make figures` from a data folder, and the curves it draws success against time from."""
import json

import numpy as np

from pad_mini import figures as fg


def test_make_figures_reads_only_the_data_folder_it_is_given(tmp_path):
    episodes = [dict(success=True, length=80), dict(success=False, length=200)] * 10
    task = dict(success_rate=0.5, mean_length_success=80.0, lengths_success=[80] * 10, episodes=episodes)
    result = dict(env="cube-single-play-v0", overall_success=0.5, mean_length_success=80.0, episodes_per_task=20,
                  tasks=[1, 2, 3, 4, 5], seed=0, per_task={str(k): task for k in range(1, 6)})
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "cpu-play-seed0-evalseed0.json").write_text(json.dumps(result))
    (tmp_path / "checkpoints").mkdir()
    log = [dict(phase="pad", step=s, loss_step1=0.1, loss_step2=0.09, loss_identity=0.3, eta=2.5, energy_gap=0.1)
           for s in (50, 100)]
    (tmp_path / "checkpoints" / "pad_cpu_cube-single-play.log.jsonl").write_text("\n".join(map(json.dumps, log)))
    out = tmp_path / "figures"
    assert fg.main(["--data", str(tmp_path), "--out", str(out), "--no-rollout"]) == 0
    assert sorted(p.name for p in out.glob("*.png")) == ["episode_lengths.png", "pad_loop.png",   # the loop reads no file
                                                         "success_per_task.png", "training_curves.png"]


def _curve_file(path, points):
    """A curve file as pad_mini.curve writes it: (snapshot name, step, minutes, success) per point."""
    pts = [dict(snapshot=n, weights="raw" if n.endswith("-raw.pt") else "final" if n == "x.pt" else "planning", step=s, wall_time_s=60 * m,
                checkpoint_sha256=n, success=v, per_task={}, outcomes={}, read_s=1.0) for n, s, m, v in points]
    path.write_text(json.dumps(dict(run="x.pt", seed=2000, episodes_per_task=10, tasks=[1, 2, 3, 4, 5], points=pts)))
    return path


def test_curves_average_seeds_over_the_points_they_share_keep_the_finished_run_and_leave_raw_weights_out(tmp_path):
    from pad_mini.curve import curves

    a = _curve_file(tmp_path / "a.json", [("step0000100.pt", 100, 1.0, 0.2), ("step0000100-raw.pt", 100, 1.0, 0.9),
                                          ("step0000200.pt", 200, 2.0, 0.4), ("x.pt", 200, 2.6, 0.6)])
    b = _curve_file(tmp_path / "b.json", [("step0000200.pt", 200, 3.0, 0.6), ("step0000100.pt", 100, 1.4, 0.0),
                                          ("x.pt", 200, 3.4, 0.8)])
    c = curves([a, b])
    np.testing.assert_array_equal(c["step"], [100, 200, 200])   # x.pt: the finished run, after its last snapshot
    np.testing.assert_allclose(c["success"].mean(0), [0.1, 0.5, 0.7])
    np.testing.assert_allclose(c["minutes"], [[1.0, 2.0, 2.6], [1.4, 3.0, 3.4]])
    assert c["seeds"] == 2


def test_make_figures_draws_success_against_time_from_curve_files(tmp_path):
    (tmp_path / "results").mkdir()
    for stem in ("lecture-play-12k-bf16", "gciql-400ep-play"):
        _curve_file(tmp_path / "results" / f"{stem}-seed0-curveset.json",
                    [("step0000100.pt", 100, 1.0, 0.2), ("step0000200.pt", 200, 2.0, 0.5)])
    out = tmp_path / "figures"
    assert fg.main(["--data", str(tmp_path), "--out", str(out), "--no-rollout"]) == 0
    assert (out / "success_against_time.png").exists()
