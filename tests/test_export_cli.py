"""`hot export` and `hot refine` through the CLI dispatcher."""
import json

import numpy as np

from task_path import any_simulated_task

from hot_core.cli import main


def test_hot_export_bad_input(tmp_path, capsys):
    assert main(["export", "no_such_task", "--stl", str(tmp_path / "x.stl")]) == 2
    assert "neither a Design file" in capsys.readouterr().err
    assert main(["export", any_simulated_task()]) == 2


def test_hot_refine_json(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["refine", any_simulated_task(), "--out", str(out), "--json", "--budget", "144000"]) == 0
    rep = json.loads(capsys.readouterr().out)
    for key in ("loss_before", "loss_after", "success", "dr_percent", "dr_per_primitive"):
        assert key in rep
    assert rep["success"]
    if rep["improved"]:
        assert rep["loss_after"] < rep["loss_before"]
    else:   # the stage-1 design is kept as it was
        assert rep["loss_after"] == rep["loss_before"] and rep["dr_percent"] == 0
    doc = json.loads(out.read_text())
    assert doc["evaluation"]["stage2"]["loss_after"] == rep["loss_after"]
    assert np.asarray(doc["action"]["values"]).ndim == 2
