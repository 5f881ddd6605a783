"""A stalled stage-1 search starts again (optimizer.cma.restarts): TorqueBolt's reference tool
on seed 1 stalls in its engage stage and gives up without restarts; started again from the
stage's first guess with another seed it passes and the action succeeds."""
import copy

from hot_core.tasks import reference_design
from hot_core.evaluate import evaluate
from hot_core.tasks import load_task

TASK, SEED = "torque_bolt", 1


def _without_restarts():
    opt = copy.deepcopy(load_task(TASK).config()["optimizer"])
    assert max(opt["cma"]["restarts"]) > 0
    opt["cma"]["restarts"] = 0
    return {"optimizer": opt}


def test_a_stalled_engage_search_starts_again_and_passes():
    again = evaluate(TASK, reference_design(TASK), seed=SEED)
    assert again.success, again.reason
    once = evaluate(TASK, reference_design(TASK), seed=SEED, overrides=_without_restarts())
    assert not once.success
    stages = once.details["stages"]
    assert stages[1]["name"] == "engage" and not stages[1]["passed"]
    assert [s["passed"] for s in again.details["stages"]][:2] == [True, True]
