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
import sys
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


def run_stage2(run) -> dict:
    """The best verified successes refined, certified and executed by the arm; the best
    verified refined tool written as refined_design.json / .stl. Each finished step is
    stored, so a resumed run skips it."""
    cfg, store, task = run.cfg["stage2"], run.store, run.settings["task"]
    t0 = time.monotonic()
    cands = verified_successes(store)
    if not cands:
        return {"status": "no verified success to refine", "refined": []}
    scores = store.stage2("robustness")
    if len(cands) > cfg["keep"]:
        for i, r in enumerate(cands):
            if r["proposal_id"] not in scores and not run._stop.is_set():
                run._status("stage2", f"stage 2: robustness of success {i + 1}/{len(cands)} (evaluation "
                                       f"{r['eval_index']}): stage 1 again at seeds {cfg['robustness_seeds']}")
                scores[r["proposal_id"]] = robustness(task, r["design"], cfg["robustness_seeds"],
                                                        run.settings["evaluation_seed"])
                store.put_stage2(r["proposal_id"], "robustness", scores[r["proposal_id"]])
    chosen = rank(cands, scores)[:cfg["keep"]]
    done = store.stage2("refined")
    for i, r in enumerate(chosen):
        pid = r["proposal_id"]
        if pid in done:
            continue
        if run._stop.is_set():
            break
        label = f"stage 2: refining success {i + 1}/{len(chosen)} (evaluation {r['eval_index']})"
        run._status("stage2", f"{label}: shape and action, then certification and the arm",
                     proposal_id=pid, eval_index=r["eval_index"])
        bar = _stage2_bar(run, label)

        def progress(rec, bar=bar, pid=pid):
            if rec.get("step") == "arm":
                run._status("stage2", "stage 2: the arm executes the refined tool in its task scene",
                             proposal_id=pid)
                return
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"loss {rec.get('loss', float('nan')):.4g} "
                                    f"{'accepted' if rec.get('accepted') else 'rejected'}", refresh=False)
            if run.on_status is not None:
                run.on_status(dict(task=task, phase="stage2", status="running", budget=run.budget,
                                    message=f"{label}: rollout {rec.get('proposal')}, loss {rec.get('loss')}",
                                    proposal_id=pid, accepted=bool(rec.get("accepted"))))
        try:
            rec = refine_candidate(task, r["design"], cfg, progress=progress)
        except ValueError as exc:           # nothing to refine (no head primitive, a stage-1 replay that fails)
            rec = {"design": None, "verified": False, "why_not": str(exc), "report": None, "arm": None}
        finally:
            if bar is not None:
                bar.close()
        rec["proposal_id"], rec["eval_index"] = pid, r["eval_index"]
        store.put_stage2(pid, "refined", rec)
        done[pid] = rec
        rep = rec["report"] or {}
        run._status("stage2", f"{label}: " + (
            f"loss {rep.get('loss_before'):.4g} -> {rep.get('loss_after'):.4g} "
            f"({rep.get('loss_change_percent'):+.2f} %), DR {rep.get('dr_percent'):.2f} %, "
            + ("verified (certified, kept by the arm)" if rec["verified"] else f"not kept: {rec['why_not']}")
            if rep else f"not refined: {rec['why_not']}"), proposal_id=pid, verified=rec["verified"])
    refined = [done[r["proposal_id"]] for r in chosen if r["proposal_id"] in done]
    good = [x for x in refined if x["verified"]]
    out = {"status": "finished" if len(refined) == len(chosen) else "stopped", "candidates": len(cands),
           "refined": [{k: x.get(k) for k in ("proposal_id", "eval_index", "verified", "why_not", "report")}
                       for x in refined],
           "robustness": {str(k): v for k, v in scores.items()}, "wall_seconds": round(time.monotonic() - t0, 3)}
    if good:
        best = min(good, key=lambda x: x["report"]["loss_after"])
        out["tool"] = write_refined(run.out_dir, best)
        out["tool"].update(proposal_id=best["proposal_id"], loss_before=best["report"]["loss_before"],
                           loss_after=best["report"]["loss_after"],
                           loss_change_percent=best["report"]["loss_change_percent"],
                           dr_percent=best["report"]["dr_percent"], arm=best["arm"])
        if run.on_refined is not None:
            run.on_refined(best["design"])
    return out

def _stage2_bar(run, label: str):
    if not run.progress:
        return None
    from tqdm import tqdm
    from hot_core.shape.config import load_shape_settings
    return tqdm(total=load_shape_settings().refine.max_rollouts, file=sys.stderr, unit="rollout",
                desc=label.replace("stage 2: ", "stage 2 "), mininterval=float(run.cfg["progress"]["refresh_s"]),
                dynamic_ncols=True)
