"""Design runs: calibration then guided search over real stage-1 evaluations.

Public API:
    DesignRun.create(task, out_dir, budget=, workers=, backend=, seed=, calibration=, method=,
                     evaluator=, evaluator_options=, timeout_s=, stop_on_success=, progress=,
                     on_evaluation=) -> DesignRun
    DesignRun.resume(out_dir, budget=, workers=, backend=, timeout_s=, ...) -> DesignRun
    run.run() -> summary dict;  run.stop() from another thread
    make_backend(name, workers, timeout_s, cfg) -> Backend (serial | local | ray)
    RunStore(run_dir): the run.sqlite store (shared with hot_core.search's SearchStore)
    plot_run(run_dir, out_png) -> path: the paper's Fig. 3 for one run
    run_job(job) -> result: one evaluation as every worker runs it
"""
from hot_core.run.backends import BACKENDS, Backend, LocalBackend, RayBackend, SerialBackend, make_backend
from hot_core.run.config import run_config
from hot_core.run.design_run import BEST_NAME, SUMMARY_NAME, DesignRun
from hot_core.run.store import STORE_NAME, RunStore
from hot_core.run.worker import run_job


def plot_run(run_dir, out_png=None, **kw):
    from hot_core.run.plot import plot_run as _plot
    return _plot(run_dir, out_png, **kw)


__all__ = ["DesignRun", "Backend", "SerialBackend", "LocalBackend", "RayBackend", "make_backend", "BACKENDS",
           "RunStore", "run_config", "run_job", "plot_run", "STORE_NAME", "BEST_NAME", "SUMMARY_NAME"]
