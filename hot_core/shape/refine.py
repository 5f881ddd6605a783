"""Stage 2: shape-action co-refinement of one successful stage-1 design.

The loop is written against a rollout callable supplied by the simulation layer:

    rollout(shape: ToolShape, action_init) -> (success: bool, loss: float, action)

It builds the tool with `shape` (deformed primitives as convex meshes, see
ToolShape.hull / export.primitive_meshes; masses from ToolShape.masses),
re-optimizes the action starting from `action_init`, and returns whether the
re-optimized rollout succeeds, its task loss and the re-optimized action. It
may return any object with `success`, `loss`, `action` attributes instead of
a tuple. An exception or a non-finite loss counts as an invalid rollout: the
proposal is rejected and refinement goes on.

Schedule (paper section "Shape-Action Co-Refinement"): from the last accepted
pair, perturb the shape along a seeded random direction; a proposal that fails
the validity filters is rejected without simulating it. A simulated proposal is
accepted when it succeeds and its loss <= L1 + epsilon * max(1, |L1|), L1 the
stage-1 loss. Acceptance grows the step (and keeps the direction while it
lowers the loss), rejection shrinks it. The result is the lowest-loss accepted
pair if that loss is strictly below L1, else the stage-1 design unchanged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from hot_core.cage import ToolShape
from hot_core.shape.config import RefineSettings, ValiditySettings, load_shape_settings
from hot_core.shape.validity import SceneBox, check_shape

Rollout = Callable[[ToolShape, Any], Any]


@dataclass(frozen=True)
class Outcome:
    success: bool
    loss: float
    action: Any


@dataclass
class RefineResult:
    shape: ToolShape
    action: Any
    loss_before: float
    loss_after: float
    success: bool
    improved: bool
    rollouts: int
    proposals: int
    history: list[dict] = field(default_factory=list)

    @property
    def dr_percent(self) -> float:
        return self.shape.dr_percent()

    @property
    def dr_per_primitive(self) -> dict[int, float]:
        return self.shape.dr_per_primitive()

    def summary(self) -> dict:
        return {
            "loss_before": self.loss_before, "loss_after": self.loss_after,
            "loss_change_percent": 100.0 * (self.loss_after - self.loss_before) / max(1.0, abs(self.loss_before)),
            "success": self.success, "improved": self.improved,
            "dr_percent": self.dr_percent,
            "dr_per_primitive": {str(k): v for k, v in self.dr_per_primitive.items()},
            "rollouts": self.rollouts, "proposals": self.proposals,
        }


def acceptance_threshold(stage1_loss: float, epsilon: float) -> float:
    """Highest loss a proposal may have and still be accepted."""
    return stage1_loss + epsilon * max(1.0, abs(stage1_loss))


def accepts(outcome: Outcome, stage1_loss: float, epsilon: float) -> bool:
    return bool(outcome.success) and math.isfinite(outcome.loss) and outcome.loss <= acceptance_threshold(stage1_loss, epsilon)


def _outcome(raw) -> Outcome:
    if isinstance(raw, Outcome):
        return raw
    if isinstance(raw, tuple) and len(raw) == 3:
        return Outcome(bool(raw[0]), float(raw[1]), raw[2])
    if all(hasattr(raw, k) for k in ("success", "loss", "action")):
        return Outcome(bool(raw.success), float(raw.loss), raw.action)
    raise TypeError(f"rollout must return (success, loss, action), got {type(raw).__name__}")


def _call(rollout: Rollout, shape: ToolShape, action) -> tuple[Outcome | None, str]:
    try:
        out = _outcome(rollout(shape, action))
    except TypeError:
        raise
    except Exception as exc:  # a blown-up simulation is invalid, not the end of refinement
        return None, f"rollout raised {type(exc).__name__}: {exc}"
    if not math.isfinite(out.loss):
        return None, "non-finite loss"
    return out, ""


def direction(shape: ToolShape, rng: np.random.Generator) -> np.ndarray:
    """A random direction over the free corners with unit RMS per-corner length (normalized units)."""
    d = rng.standard_normal(shape.dof)
    return d / np.sqrt(np.sum(d ** 2) / (shape.dof / 3))


def refine(shape0: ToolShape, action0, rollout: Rollout, *, stage1_loss: float | None = None,
           seed: int = 0, scene_boxes: Sequence[SceneBox] = (), poses=None,
           settings: RefineSettings | None = None, validity: ValiditySettings | None = None,
           progress: Callable[[dict], None] | None = None) -> RefineResult:
    """Co-refine shape and action from a successful stage-1 pair; see the module docstring.

    stage1_loss: the stage-1 loss; when None, one rollout of (shape0, action0)
    sets it (and its action becomes the start).
    """
    cfg = load_shape_settings()
    s = settings or cfg.refine
    vs = validity or cfg.validity
    if shape0.dof == 0:
        raise ValueError("the tool has no head primitive to refine")
    rollouts = proposals = 0
    if stage1_loss is None:
        base, why = _call(rollout, shape0, action0)
        rollouts += 1
        if base is None or not base.success:
            raise ValueError(f"the stage-1 design does not succeed in its rollout ({why or 'success is false'}); nothing to refine")
        stage1_loss, action0 = base.loss, base.action
    stage1_loss = float(stage1_loss)
    if not math.isfinite(stage1_loss):
        raise ValueError(f"stage-1 loss must be finite, got {stage1_loss}")
    rng = np.random.default_rng(seed)
    cur_shape, cur_action, cur_loss = shape0, action0, stage1_loss
    best: tuple[ToolShape, Any, float] | None = None
    history: list[dict] = []
    step = s.initial_step
    keep: np.ndarray | None = None
    # every proposal is cheap to filter; the cap only stops a shape that no direction can move
    max_proposals = 50 * s.max_rollouts
    while rollouts < s.max_rollouts and step >= s.min_step and proposals < max_proposals:
        d = keep if keep is not None else direction(cur_shape, rng)
        accepted = False
        for sign in ((1.0, -1.0) if s.try_opposite else (1.0,)):
            if rollouts >= s.max_rollouts:
                break
            proposals += 1
            prop = cur_shape.from_vector(cur_shape.vector() + sign * step * d).projected(vs.planarity_sweeps, vs.planarity_tolerance)
            rec = {"proposal": proposals, "step": step, "sign": sign}
            bad = check_shape(prop, scene_boxes, poses, vs, first_only=True)
            if bad:
                rec.update(accepted=False, reason=str(bad[0]))
                history.append(rec)
                continue
            out, why = _call(rollout, prop, cur_action)
            rollouts += 1
            if out is None:
                rec.update(accepted=False, reason=f"invalid rollout: {why}")
                history.append(rec)
                continue
            ok = accepts(out, stage1_loss, s.epsilon)
            rec.update(accepted=ok, loss=out.loss, success=out.success, dr_percent=prop.dr_percent(),
                       reason="" if ok else ("failed" if not out.success else "loss above threshold"))
            history.append(rec)
            if progress:
                progress(rec)
            if ok:
                improved = out.loss < cur_loss
                cur_shape, cur_action, cur_loss = prop, out.action, out.loss
                if best is None or out.loss < best[2]:
                    best = (prop, out.action, out.loss)
                keep = sign * d if improved else None
                step = min(step * s.grow, s.max_step)
                accepted = True
                break
        if not accepted:
            step *= s.shrink
            keep = None
    if best is not None and best[2] < stage1_loss:
        return RefineResult(best[0], best[1], stage1_loss, best[2], True, True, rollouts, proposals, history)
    return RefineResult(shape0, action0, stage1_loss, stage1_loss, True, False, rollouts, proposals, history)
