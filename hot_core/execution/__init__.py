"""A Design executed by an arm, in its task scene or in free space.

The layer above hot_core.arm (the arm: model, IK, timing, checks) and
hot_core.sim (the task scenes): the executor node and `hot execute` both call
execute_design, which is the one place where the choice between the task
scene and free space is made.
"""
from __future__ import annotations

import json
import time

from hot_core.arm.errors import TrajectoryRefused

__all__ = ["execute_design", "wants_task_scene", "safety_refusal"]


def _document(design) -> dict:
    """A Design (object, dict or JSON text) or a bare {"trajectory": ...} document, as a dict."""
    if isinstance(design, (str, bytes)):
        from hot_core.arm.errors import InvalidTrajectoryError
        try:
            design = json.loads(design)
        except json.JSONDecodeError as exc:
            raise InvalidTrajectoryError(f"not valid JSON: {exc}") from None
    if hasattr(design, "to_dict"):
        design = design.to_dict()
    return design


def wants_task_scene(doc: dict, task_scene: bool = True) -> bool:
    """The one rule: a Design of a known task, with its tool, runs in its task scene
    unless task_scene is False; anything else (a bare trajectory) in free space."""
    from hot_core.tasks import task_names
    return bool(task_scene and isinstance(doc, dict) and doc.get("schema") == "hot.design"
                and doc.get("task") in task_names() and doc.get("structure") is not None)


def safety_refusal(out: dict) -> dict | None:
    """A refusal for an execution whose rehearsal on the MuJoCo arm was unsafe (the
    arm's body ran into the moving scene, or the executed motion broke a published
    limit): the arm is then never commanded. None when it is safe to command."""
    if out.get("refused"):
        return None
    clear = out.get("arm_scene_clearance") or {}
    if clear.get("overlap_samples"):
        return {"reason": "collision", "message": (
            f"rehearsed on the MuJoCo arm, the arm's body ran {-clear['min_distance_m'] * 1e3:.1f} mm into the "
            f"scene ({' / '.join(clear['worst_pair'])}); not commanded")}
    bad = {k: v for k, v in (out.get("violations") or {}).items() if v}
    if bad:
        return {"reason": "limit_violation", "message": f"rehearsed on the MuJoCo arm, the motion broke the "
                                                        f"arm's limits ({bad}); not commanded"}
    return None


def execute_design(design, *, task_scene: bool = True, base_pose=None, base_z: float | None = None,
                   follow_timing: bool | None = None, cfg=None, keep: bool = False, where: str = "design") -> dict:
    """Plan a Design (or a bare {"trajectory": ...} document) for the arm, check it,
    and execute it on the MuJoCo arm: in its task scene (hot_core.execution.task_scene)
    when wants_task_scene(), else in free space. Returns a JSON-ready dict with
    success, refused (and the refusal's reason and message), scene ("task" or
    "free_space"), task and the execution report's fields; keep=True adds the
    ExecutionReport under "report" (not JSON) for commanding an arm with its plan."""
    from hot_core.arm import plan_and_execute
    from hot_core.arm.design_io import design_payload
    try:
        doc = _document(design)
        if wants_task_scene(doc, task_scene):
            from hot_core.design import Design
            from hot_core.execution.task_scene import execute_in_task
            out = execute_in_task(None, Design.from_dict(doc, where), base_pose=base_pose, base_z=base_z, cfg=cfg,
                                  follow_timing=follow_timing, keep=keep)
            out.pop("observer", None)
            out["scene"] = "task"
            return out
        traj, tool, task = design_payload(doc, where)
        report = plan_and_execute(traj, tool, base_pose=base_pose, base_z=base_z, cfg=cfg, follow_timing=follow_timing)
    except TrajectoryRefused as exc:
        return {"success": False, "refused": True, "scene": "free_space", "task": None, **exc.as_dict()}
    out = report.summary()
    out.update(refused=False, scene="free_space", task=task if report.task is None else report.task)
    if keep:
        out["report"] = report
    return out


def arm_verification(task: str, design: dict) -> dict:
    """The arm's verdict on a success (of stage 1 or stage 2): the Design executed by the
    arm in its task scene. JSON-ready; stored in the Design's evaluation["arm"]."""
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        out = execute_design(design, task_scene=True, where=f"{task} design")
    except Exception as exc:   # a verification that crashes must not stop the run: the success is not verified
        out = {"success": False, "refused": True, "reason": "error", "message": f"{type(exc).__name__}: {exc}"}
    ua, s1 = out.get("under_arm") or {}, out.get("stage1") or {}
    reasons = list(out.get("reasons") or ([f"refused ({out.get('reason')}): {out.get('message')}"]
                                          if out.get("refused") else []))
    return {"success": bool(out.get("success")), "refused": bool(out.get("refused")),
            "reason": "; ".join(reasons), "milestones": out.get("milestones"),
            "task_success": out.get("task_success"), "tracking_rms_m": out.get("tracking_rms_m"),
            "tracking_max_m": out.get("tracking_max_m"), "limit_violations": out.get("limit_violations"),
            "time_stretch": out.get("time_stretch"), "peak_contact_force_n": ua.get("peak_contact_force_n"),
            "stage1_peak_contact_force_n": s1.get("peak_contact_force_n"),
            "wall_s": round(time.perf_counter() - t0, 4), "cpu_s": round(time.process_time() - c0, 4)}
