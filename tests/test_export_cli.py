"""`hot export` and `hot refine` through the CLI dispatcher."""
import json

import numpy as np
import trimesh

from hot_core.cli import main
from hot_core.tasks import reference_design
from hot_core.shape import ToolShape
from hot_core.shape.cage import face_corners


def test_hot_export_of_a_deformed_design_file(tmp_path):
    d = reference_design("torque_bolt")
    s0 = ToolShape(d.geometry())
    o = {b: v.copy() for b, v in s0.offsets.items()}
    o[1][face_corners(1, -1).ravel()] += [0.0, -0.001, 0.0005]
    d.shape = s0.with_offsets(o).projected().to_dict()
    path = tmp_path / "d.json"
    d.to_json(path)
    stl = tmp_path / "d.stl"
    assert main(["export", str(path), "--stl", str(stl)]) == 0
    mesh = trimesh.load(stl)
    assert mesh.is_watertight and mesh.body_count == 1
    # the cube grew by 1 mm along -Y: about 21 x 21 x 1 mm^3 more than the rest tool (15694 mm^3)
    assert 15694 + 300 < mesh.volume < 15694 + 600


def test_hot_export_bad_input(tmp_path, capsys):
    assert main(["export", "no_such_task", "--stl", str(tmp_path / "x.stl")]) == 2
    assert "neither a Design file" in capsys.readouterr().err
    assert main(["export", "torque_bolt"]) == 2


def test_hot_refine_json(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["refine", "torque_bolt", "--out", str(out), "--json", "--budget", "144000"]) == 0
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
