"""Why the executor refuses a trajectory. Every refusal is raised before the
arm is commanded, so a refused trajectory never moves the arm at all."""
from __future__ import annotations


class TrajectoryRefused(ValueError):
    """Base of every refusal. `reason` is a short stable code for programs
    (reports, ROS status); the message is for people."""

    reason = "refused"

    def __init__(self, message: str, index: int | None = None, **detail):
        self.index = index
        self.detail = detail
        super().__init__(message)

    def as_dict(self) -> dict:
        out = {"reason": self.reason, "message": str(self)}
        if self.index is not None:
            out["index"] = int(self.index)
        out.update({k: v for k, v in self.detail.items() if v is not None})
        return out


class InvalidTrajectoryError(TrajectoryRefused):
    """Malformed input: wrong keys or shapes, NaN/inf, non-increasing times,
    absurd size or duration, degenerate quaternions."""
    reason = "invalid"


class UnreachableError(TrajectoryRefused):
    """Some handle pose has no inverse-kinematics solution within tolerance."""
    reason = "unreachable"


class LimitViolationError(TrajectoryRefused):
    """The motion needs the arm beyond a position, speed or time-stretch limit."""
    reason = "limit_violation"


class CollisionError(TrajectoryRefused):
    """The plan runs the arm's body into the scene or into the tool it holds."""
    reason = "collision"


class NotAtStartError(TrajectoryRefused):
    """The arm is not at the plan's first point (no approach move is planned)."""
    reason = "not_at_start"
