"""The executor's bookkeeping of what it has received, with no ROS in it.

    JobQueue(max_jobs, policy)   screened jobs waiting for the arm, bounded: put() says which
                                 job (the oldest waiting, or the new one) did not fit
    Twins(grace_s)               a Design's motion also arrives on hot/trajectory: a trajectory
                                 whose motion equals a Design's received within grace_s of it
                                 (before or after) is that Design's copy

Nothing is dropped silently: every job that leaves without running is returned to the
caller, which reports it.
"""
from __future__ import annotations

import collections
import threading
from dataclasses import dataclass, field

from hot_core.execution.inputs import QUEUE_POLICIES, same_motion


@dataclass
class Job:
    """One input to the executor: `sequence` numbers every input in order of arrival."""
    sequence: int
    source: str                  # "design" or "trajectory"
    received: float              # time.monotonic() at arrival
    payload: object = None       # raw message, then the screened document
    key: tuple | None = None     # motion_key of its trajectory, where it has one
    cut: threading.Event = field(default_factory=threading.Event)
    cut_reason: str = ""
    cut_message: str = ""

    def cut_with(self, reason: str, message: str) -> bool:
        """Ask the job to stop (first reason wins); False if it was already asked."""
        if self.cut.is_set():
            return False
        self.cut_reason, self.cut_message = reason, message
        self.cut.set()
        return True


class JobQueue:
    """Jobs waiting for the arm, at most max_jobs. A full queue drops its oldest waiting job
    (policy newest_wins) or refuses the new one (reject_when_full)."""

    def __init__(self, max_jobs: int, policy: str):
        if policy not in QUEUE_POLICIES:
            raise ValueError(f"queue policy must be one of {', '.join(QUEUE_POLICIES)}, got {policy!r}")
        if int(max_jobs) < 1:
            raise ValueError(f"queue size must be at least 1, got {max_jobs}")
        self.max_jobs, self.policy = int(max_jobs), policy
        self._jobs: collections.deque = collections.deque()
        self._cv = threading.Condition()
        self._closed = False

    def put(self, job) -> tuple[bool, list]:
        """(accepted, jobs that did not fit: the dropped oldest, or [job] itself when refused)."""
        with self._cv:
            if self._closed:
                return False, [job]
            dropped = []
            if len(self._jobs) >= self.max_jobs:
                if self.policy == "reject_when_full":
                    return False, [job]
                dropped.append(self._jobs.popleft())
            self._jobs.append(job)
            self._cv.notify()
            return True, dropped

    def get(self, timeout: float | None = None):
        """The oldest waiting job, or None after `timeout` seconds or once closed and empty."""
        with self._cv:
            if not self._jobs and not self._closed:
                self._cv.wait(timeout)
            return self._jobs.popleft() if self._jobs else None

    def drain(self) -> list:
        """Every waiting job, removed."""
        with self._cv:
            out = list(self._jobs)
            self._jobs.clear()
            return out

    def close(self) -> list:
        """No more jobs are accepted; returns those still waiting (removed)."""
        with self._cv:
            self._closed = True
            self._cv.notify_all()
        return self.drain()

    def __len__(self):
        with self._cv:
            return len(self._jobs)


class Twins:
    """Designs' motions, to recognise their copies on hot/trajectory. Times are arrival
    times (time.monotonic()), so a backlog does not change what matches: a trajectory is
    a Design's copy when their motions are equal and they arrived within grace_s of each
    other. A trajectory with no such Design yet is held (pending) until grace_s after its
    arrival has passed for the inputs processed."""

    def __init__(self, grace_s: float, max_designs: int = 1024):
        self.grace_s = float(grace_s)
        self.max_designs = int(max_designs)
        self._designs: collections.deque = collections.deque()   # (key, sequence, received)
        self._pending: list = []                                  # trajectory Jobs

    def _prune(self, now: float):
        while self._designs and (self._designs[0][2] < now - 2 * self.grace_s - 1.0
                                 or len(self._designs) > self.max_designs):
            self._designs.popleft()

    def design(self, key, sequence: int, received: float) -> list:
        """Remember a Design's motion; returns the pending trajectories that are its copies
        (removed from pending)."""
        self._prune(received)
        if key is None:
            return []
        self._designs.append((key, sequence, received))
        copies = [j for j in self._pending if abs(j.received - received) <= self.grace_s and same_motion(j.key, key)]
        self._pending = [j for j in self._pending if j not in copies]
        return copies

    def trajectory(self, job) -> tuple[int, float] | None:
        """(sequence, arrival time) of the Design this trajectory copies, or None (then it
        waits in pending, unless grace_s is 0)."""
        for key, sequence, received in reversed(self._designs):
            if abs(job.received - received) <= self.grace_s and same_motion(job.key, key):
                return sequence, received
        if self.grace_s > 0:
            self._pending.append(job)
        return None

    def due(self, upto: float) -> list:
        """Pending trajectories whose grace ended by `upto` (an arrival time every input
        before which has been processed): no Design can still claim them. Removed."""
        ready = [j for j in self._pending if j.received + self.grace_s < upto]
        self._pending = [j for j in self._pending if j not in ready]
        return ready

    def next_due(self) -> float | None:
        return min((j.received + self.grace_s for j in self._pending), default=None)

    def pending(self) -> list:
        out, self._pending = self._pending, []
        return out
