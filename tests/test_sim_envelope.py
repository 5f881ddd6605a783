"""The drive's motion envelope (hot_core.sim.envelope) and the optimizer's gate margins:
bounded, causal set-points, config errors that name the key, gates stricter than milestones
(each task's own margins: tests/tasks/). On every task with an action.envelope on the task
path; the others are skipped, saying so."""
import copy

import numpy as np
import pytest

from task_path import TASKS, any_simulated_task, need_simulated

from hot_core.tasks import reference_design
from hot_core.errors import ConfigError
from hot_core.evaluate import _setup
from hot_core.sim.envelope import DriveEnvelope
from hot_core.tasks import load_task


_SIMS: dict = {}


@pytest.fixture(params=TASKS)
def sweep(request):
    """(Simulator, Rules) of a task with a drive envelope."""
    name = request.param
    task = need_simulated(name)
    if "envelope" not in task.cfg["action"]:
        pytest.skip(f"{name} has no action.envelope")
    if name not in _SIMS:
        built, sim, tk = _setup(task, task.reference_design().geometry())
        assert sim.envelope is not None, f"{task.path.name} declares action.envelope"
        _SIMS[name] = sim, tk
    return _SIMS[name]


def _random_actions(sim, n=32, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (n, sim.K, 4)) * sim.bounds


def test_setpoints_stay_inside_the_envelope(sweep):
    sim, _ = sweep
    env = sim.envelope
    sp = sim.setpoints(_random_actions(sim)) - sim.q0
    dt = sim.dt
    v = np.diff(sp, axis=1) / dt
    a = np.diff(v, axis=1) / dt
    j = np.diff(a, axis=1) / dt
    # random knots ask for far more than the envelope: the limits are what bind here
    assert np.abs(v).max(axis=(0, 1))[0] > 0.5 * env.speed[0]
    assert np.all(np.abs(v).max(axis=(0, 1)) <= env.speed * 1.001)
    assert np.all(np.abs(a).max(axis=(0, 1)) <= env.accel * 1.02)
    assert np.all(np.abs(j).max(axis=(0, 1)) <= env.jerk * 1.05)


def test_a_stage_window_is_the_slice_of_the_whole_rollout(sweep):
    """Causal shaping: the set-points of steps [a, b) do not depend on where the window starts,
    and no knot changes the set-point before its own interval begins."""
    sim, _ = sweep
    X = _random_actions(sim, n=4, seed=1)
    full = sim.setpoints(X)
    k0, k1 = sim.K // 4 + 1, (3 * sim.K) // 4 + 1
    a, b = int(sim.knot_steps[k0]), int(sim.knot_steps[k1])
    assert np.allclose(sim.setpoints(X, a, b), full[:, a:b])
    Y = X.copy()
    Y[:, k0:] += 0.01         # knots k0 + 1.. (0-based index k0 onward) change
    changed = np.abs(sim.setpoints(Y) - full).max(axis=(0, 2)) > 0
    assert not changed[:int(sim.knot_steps[k0])].any()
    assert changed.any()


def test_limited_knots_reach_a_requested_hold(sweep):
    """A knot requested and then held is reached, without overshoot beyond rounding."""
    sim, _ = sweep
    X = np.zeros((1, sim.K, 4))
    X[0, :, 0] = -0.12                     # one step of 12 cm along x, held
    k = sim.knots(X)[0, :, 0]
    assert k[0] > -0.12 and np.isclose(k[-1], -0.12, atol=1e-6)
    assert k.min() >= -0.12 - 1e-6
    assert np.all(np.diff(k) <= 1e-12)     # monotone: no back-and-forth


def test_no_envelope_is_plain_linear_interpolation():
    name = any_simulated_task()
    built, sim, tk = _setup(name, reference_design(name).geometry(), overrides={"action": {"envelope": None}})
    assert sim.envelope is None
    X = _random_actions(sim, n=2)
    sp = sim.setpoints(X) - sim.q0
    k1 = int(sim.knot_steps[1])
    assert np.allclose(sp[:, k1 - 1], X[:, 0])


def test_a_speed_only_envelope_caps_the_speed_and_keeps_feasible_knots():
    """An envelope of speed alone is a rate limiter: knots the cap allows are reached at their time
    (the bolt task's envelope before it took the arm's acceleration and jerk)."""
    name = any_simulated_task()
    action = load_task(name).cfg["action"]
    interval = float(action["horizon_s"]) / int(action["knots"])
    cap = 0.5 * float(action["bounds"][3]) / interval        # random knots ask for up to 4x this
    built, sim, tk = _setup(name, reference_design(name).geometry(),
                            overrides={"action": {"envelope": {"speed": [0.3, 0.3, 0.3, cap]}}})
    env = sim.envelope
    assert env is not None and env.accel is None and env.smoothing_s == 0.0
    sp = sim.setpoints(_random_actions(sim)) - sim.q0
    v = np.abs(np.diff(sp, axis=1)).max(axis=(0, 1)) / sim.dt
    assert np.all(v <= env.speed * 1.001) and v[3] > 0.9 * env.speed[3]
    slow = np.zeros((1, sim.K, 4))
    slow[0, :, 3] = np.linspace(1, sim.K, sim.K) * sim.bounds[3] / sim.K    # bounds / K per interval: under the cap
    sp = sim.setpoints(slow) - sim.q0
    steps = sim.knot_steps[1:] - 1
    assert np.allclose(sp[0, steps, 3], slow[0, :, 3])


@pytest.mark.parametrize("key,value,needle", [
    ("speed", [0.3, 0.3, 0.3], "action.envelope.speed"),
    ("accel", [1.0, -1.0, 1.0, 1.0], "action.envelope.accel"),
    ("jerk", "fast", "action.envelope.jerk"),
    ("smoothing_s", 0.5, "action.envelope.smoothing_s"),
    ("speeed", [1.0, 1.0, 1.0, 1.0], "action.envelope.speeed"),
])
def test_a_malformed_envelope_names_its_key(key, value, needle):
    action = copy.deepcopy(load_task(any_simulated_task()).config()["action"])
    action["envelope"] = {"speed": [0.3] * 4, "accel": [1.5] * 4, "jerk": [30.0] * 4, "smoothing_s": 0.1}
    action["envelope"][key] = value
    with pytest.raises(ConfigError) as exc:
        DriveEnvelope.from_config(action, "task.yaml", 0.15, 0.002)
    assert needle in str(exc.value)




def test_gate_margin_on_an_unknown_threshold_is_a_config_error():
    task = load_task(any_simulated_task())
    built, sim, tk = _setup(task, reference_design(task).geometry())
    cfg = copy.deepcopy(tk.cfg)
    cfg["optimizer"]["gate_margin"] = {"no_such_threshold": 0.001}
    with pytest.raises(ConfigError) as exc:
        task.rules(task, cfg, built, sim, tk.geometry)
    assert "optimizer.gate_margin.no_such_threshold" in str(exc.value)
