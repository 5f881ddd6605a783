# Geometric outcome oracles (hot_core/search/geometric.py) for `hot bench search TASK
# --oracle geometric`: the noise they add. What each task's geometry must show lives in
# the task's own files (its YAML's oracle section, its rules module's geometric_outcome).
version: 1
noise:                      # per terminal, fixed by the oracle seed; successes are never hidden
  invalid_rate: 0.05        # the evaluation crashed: no evidence
  infeasible_rate: 0.02     # a hard constraint failed: category 0
  milestone_drop_rate: 0.03 # one milestone fewer than the geometry earns (not below 0)
  milestone_rise_rate: 0.01 # one more, never to success
  progress_sigma: 0.05      # Gaussian noise on progress, clipped to [0, 1)
