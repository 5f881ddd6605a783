"""The Design document carries the optimized action, the handle's trajectory and the
evaluation record, and survives a JSON round trip that replays to the same outcome."""
import json

import numpy as np

from hot_core.commands.evaluate import attach
from hot_core.design import Design, reference_design
from hot_core.evaluate import evaluate, replay


def test_design_round_trip_with_action_and_trajectory(tmp_path):
    d = reference_design("torque_bolt")
    ev = evaluate("torque_bolt", d, optimizer="trust_region", seed=0)
    assert ev.success
    attach(d, ev)
    path = tmp_path / "wrench.design.json"
    d.to_json(path)
    back = Design.from_json(path)
    assert back.action == json.loads(json.dumps(d.action))
    assert back.trajectory["t"] == d.trajectory["t"]
    assert np.allclose(back.trajectory["position"], d.trajectory["position"])
    assert back.evaluation["milestones"] == 3 and back.evaluation["success"] is True
    out, tr, sim, tk = replay("torque_bolt", back, back.action)
    assert out.success and out.milestones == 3
    # the stored trajectory is the replayed handle path (100 Hz)
    path_again = sim.handle_path(tr, 0, max(1, int(round(0.01 / sim.dt))))
    assert np.allclose(path_again["position"], back.trajectory["position"], atol=1e-6)
    assert np.asarray(back.trajectory["quaternion"]).shape[1] == 4


def test_evaluation_is_deterministic_for_a_seed():
    a = evaluate("sweep_balls", reference_design("sweep_balls"), optimizer="cma", seed=3)
    b = evaluate("sweep_balls", reference_design("sweep_balls"), optimizer="cma", seed=3)
    assert a.action["values"] == b.action["values"]
    assert a.milestones == b.milestones and a.loss == b.loss


def test_bad_optimizer_name_is_a_clear_error():
    import pytest
    with pytest.raises(ValueError, match="optimizer"):
        evaluate("torque_bolt", reference_design("torque_bolt"), optimizer="adam")
