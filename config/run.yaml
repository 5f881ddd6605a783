# Design runs (hot_core/run, `hot design`, the designer node). Every number a
# run uses lives here; the command line and node parameters override the
# first block.
version: 1
defaults:
  method: bass2              # searcher (hot_core.search.METHODS)
  budget: 2000               # evaluations, calibration included
  calibration: 200           # calibration evaluations (uniform random terminals);
                             # search.yaml's 9800 is the paper's 140-worker figure
  backend: local             # serial | local | ray
  workers: 0                 # 0: one per core (os.cpu_count())
  seed: 0                    # seed of the search (its calibration draws and its choices)
  stop_on_success: true      # a design run's job is its first working tool
  evaluator: hot_core.evaluate:evaluate   # MODULE:FUNCTION(task, design, seed=..., **options)
timeouts:
  # A crash guard, not a budget: an evaluation stops on counts (the task's
  # optimizer.budget_steps), so it ends by itself in seconds; a worker still busy
  # after this wall time has hung and is killed (its evaluation is invalid, and
  # never stored as an outcome).
  evaluation_s: 600.0
  worker_start_s: 120.0      # a local worker that is not ready by then failed to start
  kill_grace_s: 1.0          # SIGTERM first, SIGKILL after this
local:
  start_method: forkserver   # never fork: the parent may hold rclpy, Ray or MuJoCo threads
  prefetch: 1                # jobs queued per worker behind the running one: no idle gap while
                             # the coordinator stores, observes and proposes (measured: 0.6 s a job)
  # imported once per worker before its first job, by evaluator (cma alone pulls in
  # scipy.stats and matplotlib: seconds); other evaluators preload nothing
  preload:
    hot_core.evaluate:evaluate: [numpy, mujoco, hot_core.evaluate, hot_core.optimize.stage1, hot_core.sim.scene, hot_core.sim.rollout]
ray:
  address: null              # null: $HOT_RAY_ADDRESS if set, else a private local instance;
                             # "auto" or "ray://host:port": an existing cluster
  num_cpus: null             # for a private instance; null: the number of workers
  cpus_per_evaluation: 1
  poll_s: 0.2                # ray.wait timeout while waiting for results
progress:
  refresh_s: 0.5             # tqdm's minimum interval between redraws
  status_interval_s: 1.0     # least time between two space-sweep statuses (hot/progress, phase "space")
schedule:
  # in_order: results reach the searcher in proposal order, and proposal n is made right
  # after the result of proposal n - lag is observed. The same task and seed then give the
  # same evaluations in the same order and the same first success with any number of
  # workers, whichever worker finishes first, and after a resume. false: in arrival order
  # (workers never wait for an older proposal; runs do not repeat themselves).
  in_order: true
  # proposals outstanding: a run setting (hot design --lag), stored with the run, not a
  # function of the worker count. Each worker needs 1 + local.prefetch of them to stay busy,
  # so 6 keeps up to 3 workers busy; a cluster needs a larger lag (140 workers: 280).
  lag: 6
plot:
  window: 100                # rolling window of Fig. 3 (evaluations)
  dpi: 120
  size_in: [9.5, 4.5]
seeds:
  # every evaluation's stage-1 seed (the reference implementation's optimizer seed is 0 on
  # every task): an evaluation is then a function of the structure alone, the same in every
  # run and every method, which is what lets runs share outcomes (below)
  evaluation: 0
outcomes:
  # The machine's outcome store (hot_core/run/outcomes.py): every real evaluation and the
  # arm's verdict on it, keyed by the task config, the evaluation code, the structure and
  # the seed; a run reads a stored result instead of evaluating the structure again.
  enabled: true
  path: null                 # null: outcomes.sqlite in the cache directory ($HOT_CACHE_DIR or ~/.cache/hot)
  busy_timeout_s: 30
  # evaluators whose results are reproducible evaluations (a test evaluator that sleeps,
  # fails on purpose or hashes its input is not stored)
  evaluators: [hot_core.evaluate:evaluate]
arm_verification:
  # A stage-1 success counts only once the arm has executed it in its task scene
  # (hot_core.execution.execute_design: plan, checks, the MuJoCo RM75-B with its
  # compliant wrist, the task's own milestones). One the arm loses is stored with
  # the arm's reason, the searcher sees it as not a success, and the search goes on.
  enabled: true
  # evaluators whose results carry an action the arm can execute (a synthetic
  # evaluator's do not: its successes are not verified)
  evaluators: [hot_core.evaluate:evaluate]
stage2:
  # After the search ends with a verified success, a design run goes on as the paper's
  # pipeline does (hot_core/run/refinement.py): the best `keep` certified, arm-verified
  # successes (ranked by robustness when there are more: the share of stage-1 re-runs at
  # robustness_seeds that succeed and certify, then the loss) are refined in shape and action
  # (config/shape.yaml refine), certified and executed by the arm again; the best verified
  # refined tool is written as RUN/refined_design.json and RUN/refined_design.stl.
  enabled: true              # hot design --no-refine turns it off for one run
  keep: 1                    # successes refined (hot design --keep-going collects more to choose from)
  robustness_seeds: [1, 2]   # stage-1 seeds re-run per candidate, only when there are more than `keep`
  seed: 0                    # seed of stage 2's perturbation directions and re-optimizations
  budget_steps: null         # steps per action re-optimization (null: the task's optimizer.stage_budget_steps)
