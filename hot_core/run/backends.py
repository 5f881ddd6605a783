"""Evaluator backends behind one interface: serial, local processes and Ray.

    backend.start()                  start workers (blocks until they are ready)
    backend.free() -> int            how many more jobs it takes now
    backend.submit(job)              hand one job over (only while free() > 0)
    backend.wait(timeout_s) -> list  finished results (run_job dicts), possibly empty;
                                     a job past its timeout or a worker that died comes
                                     back as an invalid result, and its worker is replaced
    backend.in_flight -> {proposal_id: job}
    backend.close()                  stop everything, killing unfinished jobs

Only job and result dicts cross the boundary (hot_core.run.worker).
"""
from __future__ import annotations

import multiprocessing as mp
import os
import time
from multiprocessing.connection import wait as mp_wait

from hot_core.run.worker import invalid_result, run_job, serve

BACKENDS = ("serial", "local", "ray")


class Backend:
    name = "base"

    def __init__(self, workers: int, timeout_s: float):
        if int(workers) != workers or workers < 1:
            raise ValueError(f"workers must be a positive integer, got {workers!r}")
        if not timeout_s or timeout_s <= 0:
            raise ValueError(f"the evaluation timeout must be positive, got {timeout_s!r}")
        self.workers = int(workers)
        self.timeout_s = float(timeout_s)
        self.in_flight: dict[int, dict] = {}
        self.replaced = 0  # workers killed or lost and started again

    def start(self):
        pass

    def free(self) -> int:
        return self.workers - len(self.in_flight)

    def submit(self, job: dict):
        raise NotImplementedError

    def running_seconds(self) -> float:
        """Seconds the jobs now running have run: their share of busy time if cut short."""
        return 0.0

    def wait(self, timeout_s: float) -> list[dict]:
        raise NotImplementedError

    def close(self):
        pass

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.close()


class SerialBackend(Backend):
    """In this process, one job at a time. Catches exceptions and NaN like the others,
    but cannot interrupt a hang: use a process backend where timeouts matter."""
    name = "serial"

    def __init__(self, workers: int = 1, timeout_s: float = 1e9):
        super().__init__(1, timeout_s)

    def submit(self, job):
        if self.free() < 1:
            raise RuntimeError("serial backend is busy")
        self.in_flight[job["proposal_id"]] = job

    def wait(self, timeout_s):
        if not self.in_flight:
            return []
        pid, job = next(iter(self.in_flight.items()))
        res = run_job(job)
        del self.in_flight[pid]
        return [res]


class _Slot:
    def __init__(self, proc, conn):
        self.proc, self.conn = proc, conn
        self.ready = False
        self.name = ""
        self.jobs: list[dict] = []   # sent, in order; jobs[0] runs once `running` is set
        self.running = False
        self.t_start = 0.0
        self.t_spawn = time.monotonic()


class LocalBackend(Backend):
    """One OS process per worker, each with its own pipe, so that a hung worker can be
    killed and replaced without touching the others (a ProcessPoolExecutor cannot).

    prefetch: jobs queued in a worker's pipe behind the one it runs, so it starts the
    next evaluation without waiting for the coordinator to store, observe and propose."""
    name = "local"

    def __init__(self, workers: int, timeout_s: float, start_method: str = "forkserver",
                 start_timeout_s: float = 120.0, kill_grace_s: float = 1.0, preload=(), prefetch: int = 1):
        super().__init__(workers, timeout_s)
        if start_method not in mp.get_all_start_methods():
            raise ValueError(f"start method {start_method!r} is not available here; "
                             f"choose one of {', '.join(mp.get_all_start_methods())}")
        if int(prefetch) != prefetch or prefetch < 0:
            raise ValueError(f"prefetch must be a non-negative integer, got {prefetch!r}")
        self.ctx = mp.get_context(start_method)
        if start_method == "forkserver":
            self.ctx.set_forkserver_preload(["hot_core.run.worker"])
        self.start_timeout_s = float(start_timeout_s)
        self.kill_grace_s = float(kill_grace_s)
        self.preload = list(preload)
        self.depth = 1 + int(prefetch)
        self.slots: list[_Slot] = []
        self.backlog: list[dict] = []  # queued behind a worker that was lost: sent again, not failed

    def _spawn(self) -> _Slot:
        parent, child = self.ctx.Pipe(duplex=True)
        proc = self.ctx.Process(target=serve, args=(child, self.preload), daemon=True,
                                name="hot-eval-worker")
        proc.start()
        child.close()
        return _Slot(proc, parent)

    def start(self):
        self.slots = [self._spawn() for _ in range(self.workers)]
        deadline = time.monotonic() + self.start_timeout_s
        while not all(s.ready for s in self.slots):
            left = deadline - time.monotonic()
            if left <= 0:
                self.close()
                raise RuntimeError(f"local workers not ready after {self.start_timeout_s:.0f} s")
            self._collect(min(left, 0.5), [])

    def free(self):
        room = sum(self.depth - len(s.jobs) for s in self.slots if s.ready)
        return max(0, room - len(self.backlog))

    def _place(self, job) -> bool:
        ready = [s for s in self.slots if s.ready and len(s.jobs) < self.depth]
        if not ready:
            return False
        s = min(ready, key=lambda x: len(x.jobs))  # an idle worker first
        s.jobs.append(job)
        try:
            s.conn.send(job)
        except OSError:
            pass  # it died since the last look: _collect sees its sentinel and re-sends this job
        return True

    def submit(self, job):
        if self.free() < 1 or not self._place(job):
            raise RuntimeError("no free local worker")
        self.in_flight[job["proposal_id"]] = job

    def _kill(self, slot: _Slot):
        try:
            slot.conn.close()
        except OSError:
            pass
        if slot.proc.is_alive():
            slot.proc.terminate()
            slot.proc.join(self.kill_grace_s)
            if slot.proc.is_alive():
                slot.proc.kill()
                slot.proc.join(self.kill_grace_s)

    def _replace(self, i: int, out: list, reason: str):
        slot = self.slots[i]
        jobs = list(slot.jobs)
        if jobs and slot.running:
            # Only the job it was running is to blame; the ones queued behind it go again.
            culprit = jobs.pop(0)
            out.append(invalid_result(culprit, reason, time.monotonic() - slot.t_start, slot.name))
            self.in_flight.pop(culprit["proposal_id"], None)
        self.backlog.extend(jobs)
        self._kill(slot)
        self.slots[i] = self._spawn()
        self.replaced += 1

    def _drain(self, s: _Slot, out: list):
        """Every message waiting in a worker's pipe, in order."""
        while s.conn.poll():
            kind, payload = s.conn.recv()
            if kind == "ready":
                s.ready, s.name = True, payload
            elif kind == "started":
                s.running, s.t_start = True, time.monotonic()
            elif kind == "result":
                done = s.jobs.pop(0) if s.jobs else None
                if done is not None:
                    self.in_flight.pop(done["proposal_id"], None)
                s.running = False
                out.append(payload)

    def _collect(self, timeout_s, out):
        now = time.monotonic()
        # Wake no later than the nearest deadline so a hang is noticed on time.
        for s in self.slots:
            if s.running:
                timeout_s = min(timeout_s, max(0.0, s.t_start + self.timeout_s - now))
            elif not s.ready:
                timeout_s = min(timeout_s, max(0.0, s.t_spawn + self.start_timeout_s - now))
        waitables = {}
        for i, s in enumerate(self.slots):
            waitables[s.conn] = i
            waitables[s.proc.sentinel] = i
        ready = mp_wait(list(waitables), timeout=timeout_s)
        for i in sorted({waitables[r] for r in ready}):
            s = self.slots[i]
            try:
                self._drain(s, out)
                if not s.proc.is_alive():
                    self._drain(s, out)  # what it sent between the last poll and its death
                    raise EOFError
            except (EOFError, OSError):
                s.proc.join(0.1)
                self._replace(i, out, f"worker process died (exit code {s.proc.exitcode})")
        now = time.monotonic()
        for i, s in enumerate(self.slots):
            if s.running and now - s.t_start > self.timeout_s:
                self._replace(i, out, f"timed out after {self.timeout_s:g} s; worker killed and replaced")
            elif not s.ready and now - s.t_spawn > self.start_timeout_s:
                self._replace(i, out, "worker did not start")
        while self.backlog and self._place(self.backlog[0]):
            self.backlog.pop(0)

    def wait(self, timeout_s):
        out: list[dict] = []
        self._collect(timeout_s, out)
        return out

    def running_seconds(self):
        now = time.monotonic()
        return sum(now - s.t_start for s in self.slots if s.running)

    def close(self):
        for s in self.slots:
            try:
                s.conn.send(None)
            except (OSError, ValueError):
                pass
        for s in self.slots:
            if not s.jobs:
                s.proc.join(self.kill_grace_s)
            self._kill(s)
        self.slots = []
        self.backlog = []
        self.in_flight.clear()


def _ray_run_job(job):
    return run_job(job)


class RayBackend(Backend):
    """Ray tasks, one CPU each. Without an address it starts a private local instance;
    with one ("auto", "ray://host:port") it joins that cluster, whose workers import
    hot_core from their own install and build their models locally."""
    name = "ray"

    def __init__(self, workers: int, timeout_s: float, address=None, num_cpus=None,
                 cpus_per_evaluation: float = 1.0, poll_s: float = 0.2):
        super().__init__(workers, timeout_s)
        self.address, self.num_cpus = address, num_cpus
        self.cpus = float(cpus_per_evaluation)
        self.poll_s = float(poll_s)
        self.refs: dict = {}  # ObjectRef -> (job, t_start)
        self._owns_ray = False

    def start(self):
        try:
            import ray
        except ImportError as exc:
            raise RuntimeError(f"the ray backend needs the 'ray' package: {exc}") from None
        self.ray = ray
        if not ray.is_initialized():
            kw = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
            if self.address:
                ray.init(address=self.address, **kw)
            else:
                ray.init(num_cpus=int(self.num_cpus or self.workers), **kw)
            self._owns_ray = True
        self.remote = ray.remote(num_cpus=self.cpus, max_retries=0)(_ray_run_job)

    def submit(self, job):
        if self.free() < 1:
            raise RuntimeError("all ray slots are busy")
        ref = self.remote.remote(job)
        self.refs[ref] = (job, time.monotonic())
        self.in_flight[job["proposal_id"]] = job

    def wait(self, timeout_s):
        ray = self.ray
        out = []
        if not self.refs:
            time.sleep(min(timeout_s, self.poll_s))
            return out
        now = time.monotonic()
        nearest = min(t + self.timeout_s for _, t in self.refs.values())
        t_wait = max(0.0, min(timeout_s, nearest - now))
        done, _ = ray.wait(list(self.refs), num_returns=1, timeout=t_wait)
        if done:
            done, _ = ray.wait(list(self.refs), num_returns=len(self.refs), timeout=0)
        for ref in done:
            job, t0 = self.refs.pop(ref)
            self.in_flight.pop(job["proposal_id"], None)
            try:
                out.append(ray.get(ref))
            except Exception as exc:  # a dead Ray worker or a lost node: no evidence, go on
                out.append(invalid_result(job, f"ray task failed: {type(exc).__name__}: {str(exc)[:300]}",
                                          time.monotonic() - t0))
                self.replaced += 1
        now = time.monotonic()
        for ref, (job, t0) in list(self.refs.items()):
            if now - t0 > self.timeout_s:
                ray.cancel(ref, force=True)   # force kills the worker process; Ray starts another
                self.refs.pop(ref)
                self.in_flight.pop(job["proposal_id"], None)
                out.append(invalid_result(job, f"timed out after {self.timeout_s:g} s; ray task cancelled",
                                          now - t0))
                self.replaced += 1
        return out

    def running_seconds(self):
        now = time.monotonic()
        return sum(now - t for _, t in self.refs.values())

    def close(self):
        ray = getattr(self, "ray", None)
        if ray is None:
            return
        for ref in list(self.refs):
            try:
                ray.cancel(ref, force=True)
            except Exception:
                pass
        self.refs.clear()
        self.in_flight.clear()
        if self._owns_ray:
            ray.shutdown()


def make_backend(name: str, workers: int, timeout_s: float, cfg: dict, evaluator: str | None = None) -> Backend:
    """A backend by name with its settings from config/run.yaml."""
    if name == "serial":
        return SerialBackend(1, timeout_s)
    if name == "local":
        loc = cfg.get("local", {})
        t = cfg.get("timeouts", {})
        return LocalBackend(workers, timeout_s, start_method=loc.get("start_method", "forkserver"),
                            start_timeout_s=float(t.get("worker_start_s", 120.0)),
                            kill_grace_s=float(t.get("kill_grace_s", 1.0)), preload=(loc.get("preload") or {}).get(evaluator, ()),
                            prefetch=int(loc.get("prefetch", 1)))
    if name == "ray":
        r = cfg.get("ray", {})
        address = r.get("address") or os.environ.get("HOT_RAY_ADDRESS")
        return RayBackend(workers, timeout_s, address=address, num_cpus=r.get("num_cpus"),
                          cpus_per_evaluation=float(r.get("cpus_per_evaluation", 1)), poll_s=float(r.get("poll_s", 0.2)))
    raise ValueError(f"unknown backend {name!r}; choose one of {', '.join(BACKENDS)}")
