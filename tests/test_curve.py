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


def test_finish_g_trains_g_alone_on_a_snapshot_and_the_curve_keeps_it_apart(small_dataset, tmp_path):
    import torch

    from pad_mini.checkpoint import load_raw
    from pad_mini.finish import finish, finished_path

    cfg = preset("tiny")
    cfg = replace(cfg, train=replace(one_phase(cfg.train, steps=20), idm_final_steps=5, ema_decay=0.9))
    out = tmp_path / "tiny.pt"
    train(cfg, small_dataset, out, progress=False, snapshot_every=10)
    snap = out.with_name("tiny.snapshots") / "step0000010.pt"
    done = finish(snap, 7, progress=False)
    assert done == finished_path(snap, 7) and done.parent.name == "g7"
    before, after = load_raw(snap), load_raw(done)
    assert after["step"] == 10 and after["idm_step"] == 7 and after["weights"] == "ema+g"
    assert after["wall_time_s"] > before["wall_time_s"]
    for k, v in before["model"].items():                      # the encoder and energy stay frozen
        assert torch.equal(v, after["model"][k]), k
    assert any(not torch.equal(v, after["idm"][k]) for k, v in before["idm"].items())   # g moved
    assert finish(snap, 7) == done                             # kept, not trained again
    result = tmp_path / "curve.json"
    assert curve_main([str(out), "--episodes", "1", "--steps", "10", "--workers", "1", "--finish-g", "7",
                       "--out", str(result)]) == 0
    points = json.loads(result.read_text())["points"]
    assert [(p["snapshot"], p["weights"]) for p in points] == [("g7/step0000010.pt", "ema+g")]
    # a curve read one way is not continued another way
    assert curve_main([str(out), "--episodes", "1", "--steps", "10", "--workers", "1", "--out", str(result)]) == 2
    assert curve_main([str(out), "--finish-g", "-1", "--out", str(tmp_path / "other.json")]) == 2
