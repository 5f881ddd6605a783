"""Stage 2 of a design run: after the search, the best verified successes are refined.

The paper's pipeline goes on from stage 1's working structures: the robust ones are refined
in shape and action (stage 2), and the refined tools are what gets printed and used. A design
run does the same once its search ends with a verified success (config/run.yaml `stage2`):

1. candidates: every certified, arm-verified stage-1 success of the run;
2. ranking, when there are more than `keep`: by robustness, the share of stage-1 re-runs at
   `robustness_seeds` that succeed and hold at the certification steps, then by stage-1 loss;
3. each of the best `keep` is refined (hot_core.shape.simulate.refine_design: shape and
   action co-refined, the result certified), then executed by the arm in its task scene;
4. the run's refined tool is the best verified refined one (lowest stage-2 loss): its Design
   (with the stage-1 design it came from), its STL and the arm's verdict are written into the
   run directory. A refined tool the arm loses is reported and not kept: the stage-1 design
   stays the run's tool.

Every step is stored in the run store (run_stage2) as it ends, so a resumed run skips what is
done; a refinement cut short by a kill starts again from its stage-1 design.
"""
from __future__ import annotations

import json
import time

REFINED_NAME = "refined_design.json"
REFINED_STL = "refined_design.stl"


def verified_successes(store) -> list[dict]:
    """(row with its design) of every stage-1 success of the run the arm verified, in evaluation order."""
    from hot_core.design import verification
    return [r for r in store.rows(with_design=True) if r["success"] and verification(r["design"])[0]]


def robustness(task: str, design: dict, seeds, evaluation_seed: int) -> dict:
    """Stage 1 again at other seeds: how many succeed and hold at the certification steps."""
    from hot_core.design import Design
    from hot_core.evaluate import evaluate
    d = Design.from_dict(design)
    d.action = d.trajectory = None
    runs = []
    for seed in seeds:
        if seed == evaluation_seed:
            continue                       # the run's own evaluation: a success already
        ev = evaluate(task, d, seed=seed)
        runs.append({"seed": seed, "success": bool(ev.success), "milestones": ev.milestones,
                     "core_seconds": ev.core_seconds})
    won = 1 + sum(r["success"] for r in runs)
    return {"successes": won, "runs": 1 + len(runs), "share": won / (1 + len(runs)), "seeds": runs}


def rank(candidates: list[dict], scores: dict[int, dict]) -> list[dict]:
    """Most robust first, then the lower stage-1 loss, then the earlier evaluation."""
    def key(r):
        loss = r.get("loss")
        return (-scores.get(r["proposal_id"], {}).get("share", 1.0),
                loss if loss is not None else float("inf"), r["eval_index"])
    return sorted(candidates, key=key)


def refine_candidate(task: str, design: dict, settings: dict, progress=None) -> dict:
    """One stage-1 success refined, certified and executed by the arm. Returns a JSON-ready
    record: the refined Design (evaluation: its stage-2 report, certification, the arm's
    verdict; provenance: the stage-1 design), and whether it is a verified tool."""
    from hot_core.design import Design, verification
    from hot_core.execution import arm_verification
    from hot_core.shape.simulate import refine_design
    t0, c0 = time.perf_counter(), time.process_time()
    stage1 = Design.from_dict(design)
    refined, _, report = refine_design(stage1, seed=settings["seed"], budget_steps=settings["budget_steps"],
                                       progress=progress)
    doc = refined.to_dict()
    ev = doc["evaluation"]
    ev["certified"] = bool(report["certified"])
    ev["success"] = bool(report["success"] and report["certified"])
    if progress:
        progress({"step": "arm"})
    ev["arm"] = arm_verification(task, doc) if ev["success"] else None
    if ev["arm"] is not None and not ev["arm"]["success"]:
        ev["success"] = False
        ev["reason"] = "refined tool lost under the arm: " + ev["arm"]["reason"]
    stage1_doc = dict(design)
    stage1_doc.pop("trajectory", None)       # the refined design keeps its own path; the stage-1 one is in the run store
    doc["provenance"]["stage2"]["stage1_design"] = stage1_doc
    verified, why = verification(doc)
    return {"design": doc, "verified": verified, "why_not": why, "report": {
        k: report[k] for k in ("loss_before", "loss_after", "loss_change_percent", "improved", "dr_percent",
                               "rollouts", "proposals", "certified", "core_seconds")},
        "arm": ev["arm"], "wall_s": round(time.perf_counter() - t0, 3), "cpu_s": round(time.process_time() - c0, 3)}


def write_refined(run_dir, record: dict) -> dict:
    """The run's refined tool: its Design JSON and printable STL in the run directory."""
    from pathlib import Path

    from hot_core.design import Design
    from hot_core.shape.export import as_shape, export_stl
    run_dir = Path(run_dir)
    path = run_dir / REFINED_NAME
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record["design"], indent=1) + "\n")
    tmp.replace(path)
    stl = export_stl(as_shape(Design.from_dict(record["design"])), run_dir / REFINED_STL).as_dict()
    return {"design": str(path), "stl": stl["path"], "watertight": stl["watertight"], "solids": stl["bodies"]}
