"""Reading a run's snapshots on the curve set (``python -m pad_mini.curve``)."""
import json
from dataclasses import replace

from pad_mini.config import one_phase, preset
from pad_mini.curve import main as curve_main
from pad_mini.train import train


def test_curve_reads_the_snapshots_asked_for_then_the_finished_run_and_refuses_a_bad_step(small_dataset, tmp_path):
    cfg = preset("tiny")
    cfg = replace(cfg, train=replace(one_phase(cfg.train, steps=20), idm_final_steps=5))
    out = tmp_path / "tiny.pt"
    train(cfg, small_dataset, out, progress=False, snapshot_every=10)
    result = tmp_path / "curve.json"
    assert curve_main([str(out), "--steps", "ten", "--out", str(result)]) == 2
    assert not result.exists()
    assert curve_main([str(out), "--episodes", "1", "--steps", "10", "final", "--workers", "1", "--out", str(result)]) == 0
    points = json.loads(result.read_text())["points"]
    assert [p["step"] for p in points] == [10, 20] and points[-1]["weights"] == "final"
    assert [len(o) for o in points[0]["outcomes"].values()] == [1] * 5            # one episode of each task
