"""MuJoCo side of HOT: task scenes and tools built with mujoco.MjSpec (scene.py),
batched rollouts and the action parameterization (rollout.py), and water for
a task with a pool (passive.py). Every entry point takes the loaded task (hot_core.tasks.Task).

Entry points other code uses:
    build_model(task, geometry, timestep=None, overrides=None, edit_spec=None) -> BuiltModel
    Simulator(built, horizon_s, knots, bounds).rollout_action(action) -> Trace
    hot_core.evaluate.evaluate(task, design_or_geometry, ...) -> Evaluation
    hot_core.evaluate.replay(task, design, action) -> (Outcome, Trace, Simulator, Rules)
"""
