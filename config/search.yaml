# BASS structural search defaults (hot_core/search). Every number the search
# uses lives here; task YAMLs supply the rollout policy (grammar.rollout).
version: 1
prior:
  kappa: 2.0                 # prior strength per level (paper: kappa_l = 2)
  smoothing: 0.5             # continuation mean = (survived + s) / (at_risk + 2 s)
  max_bins: 2                # automatic bins per stage: min(max_bins, unique samples - 1)
  threshold_samples: interior  # 'interior' keeps only 0 < p < 1; 'all' keeps every failed run
calibration_budget: 9800     # default for design runs (paper: 70 x 140 workers)
calibration_sample_tries: 128  # uniform draws for an unseen terminal before drawing from the list of unseen ones (swept spaces)
# BASS stages of a task = the milestone count of its YAML (hot_core.search.config.stages_for);
# this is for a search without a task (toy spaces). Bins may be fixed per task.
default_stages: 3
pending:
  concentration_floor: 1.0e-12
  concentration_degenerate: 1.0e15
rollout:
  default_policy: uniform    # when the task YAML names none
pooled:                      # hot_core/search/pooled.py (the README measures each switch)
  mode_twins: true           # a guided near miss (top failing category) is retried in every other mode
  task_bins: false           # false: progress bins learned on every stage; true: bins_per_stage above
  # adaptive calibration: the uniform draws end (before calibration_budget) once this many
  # reached the last stage and at least calibration_min were observed; 0 hits: never early
  calibration_last_stage_hits: 8
  calibration_min: 200
uct:
  exploration: 0.5           # UCB constant on max-backed-up rewards in [0, 1]
store:
  busy_timeout_s: 30
bench:
  budget: 40000              # evaluations per run before giving up (paper Table 2a limit)
  calibration_budget: 980
  seeds: 10
  methods: [pooled, bass2, bass1, thompson, uct, random]
  ablation:
    calibration_budgets: [9800, 980, 0]
    lookahead: [2, 1]
    budget: 40000
  design:                     # hot bench design TASK: real evaluations (hot_core/benchmarks/design.py)
    methods: [random, pooled, bass2]
    seeds: 5
    budget: 2000              # evaluations per design run before it gives up
    calibration: 100          # uniform random evaluations that open each run (the demo's)
    density: 2000             # uniform draws that measure random search's success density
    density_seed: 10007       # its own seed: the density sample is independent of the runs' calibrations
  proposal_cost:              # hot bench search TASK --proposal-cost
    proposals: 400            # guided proposals timed per method and pipeline depth
    pending: 140              # evaluations in flight (the paper ran 140 workers)
    methods: [pooled, bass2]
oracle:
  replay:
    missing: invalid         # terminals absent from the CSV: 'invalid' or 'failure'
