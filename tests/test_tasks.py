import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mjthread
from mjthread import distance, make_backend, make_tasks


@settings(max_examples=15)
@given(st.integers(0, 2**32 - 1), st.integers(1, 3), st.integers(1, 12))
def test_tasks_are_viable_reproducible_and_reached_by_their_moves(seed, moves, count):
    backend = make_backend("kinematic", n_nodes=12)
    tasks = make_tasks(backend, count, moves=moves, rng=np.random.default_rng(seed))
    assert len(tasks) == count and tasks.moves == moves
    assert tasks.start.shape == tasks.goal.shape == (count, 12, 2)
    assert (tasks.initial_distance > 0.1).all()
    again = make_tasks(backend, count, moves=moves, rng=np.random.default_rng(seed))
    assert np.array_equal(tasks.start, again.start) and np.array_equal(tasks.goal, again.goal)
    state = tasks.start
    for k in range(moves):
        state = backend.apply(state, tasks.nodes[:, k], tasks.targets[:, k])
    assert np.array_equal(state, tasks.goal)


def test_threshold_is_respected():
    tasks = make_tasks(make_backend("kinematic"), 32, moves=1, rng=np.random.default_rng(0), threshold=0.4)
    assert (distance(tasks.start, tasks.goal) > 0.4).all()


def test_subset_selects_tasks():
    tasks = make_tasks(make_backend("kinematic"), 5, moves=2, rng=np.random.default_rng(0))
    part = tasks.subset([1, 3])
    assert np.array_equal(part.goal, tasks.goal[[1, 3]]) and part.nodes.shape == (2, 2)


@pytest.mark.parametrize("kwargs, match", [({"moves": 0}, "moves"), ({"moves": 1, "threshold": -1}, "threshold"), ({"moves": 1.5}, "moves")])
def test_bad_task_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_tasks(make_backend("kinematic"), 4, rng=np.random.default_rng(0), **kwargs)


def test_bad_count():
    with pytest.raises(ValueError, match="count"):
        make_tasks(make_backend("kinematic"), 0, moves=1, rng=np.random.default_rng(0))


def test_impossible_threshold_fails_instead_of_looping():
    with pytest.raises(ValueError, match="threshold"):
        make_tasks(make_backend("kinematic", n_nodes=4), 2, moves=1, rng=np.random.default_rng(0), threshold=5.0)


def test_a_shape_added_to_the_registry_redraws_no_task(monkeypatch):
    """Shape goals are drawn from `shapes=` (default GOAL_SHAPES), not from the registry: a seventh shape
    leaves every task of today's six bit-identical, and joins a distribution only when it is named."""
    from mjthread import shapes as registry

    backend = mjthread.make_backend("kinematic")
    draw = lambda **kw: mjthread.make_tasks(backend, 64, moves=1, rng=np.random.default_rng(5), goals="shapes", **kw)
    before = draw()
    monkeypatch.setattr(registry, "SHAPES", registry.SHAPES + ("hook",))
    real = registry.shape_turns
    monkeypatch.setattr(registry, "shape_turns", lambda name, turns, limit: np.full(turns, limit / 2) if name == "hook" else real(name, turns, limit))
    after = draw()
    assert np.array_equal(before.goal, after.goal) and np.array_equal(before.start, after.start)
    assert np.array_equal(draw(shapes=registry.GOAL_SHAPES).goal, before.goal)
    assert not np.array_equal(draw(shapes=registry.GOAL_SHAPES + ("hook",)).goal, before.goal)


@pytest.mark.parametrize("backend_name", ["kinematic", "mujoco"])
def test_one_shape_alone_draws_only_that_shape(backend_name):
    backend = mjthread.make_backend(backend_name, **({"observation": "raster"} if backend_name == "mujoco" else {}))
    tasks = mjthread.make_tasks(backend, 4 if backend_name == "mujoco" else 32, moves=1, rng=np.random.default_rng(1),
                                goals="shapes", shapes=("line",))
    ends = np.linalg.norm(tasks.goal[:, -1] - tasks.goal[:, 0], axis=1)
    assert (ends > 0.9 * (backend.n_nodes - 1) * backend.spacing).all()  # straight: its ends a thread's length apart


def test_an_evaluation_of_shape_goals_records_its_shapes():
    from evolve import load_policy

    policy = load_policy("closed-loop-traced-shift-k16-s0")
    result = policy.evaluate(tasks=8, goals="shapes", actions=2, shapes=("u", "s"))
    assert result["shapes"] == ["u", "s"] and "shapes" not in policy.evaluate(tasks=8, actions=2)
    assert result["policy"]["mean"] == policy.evaluate(tasks=8, goals="shapes", actions=2, shapes="u,s")["policy"]["mean"]


def test_a_run_trains_on_the_shapes_it_names_and_records_them(tmp_path):
    from conftest import tiny
    from evolve import Run
    from evolve.presets import ConfigError
    from mjthread.shapes import GOAL_SHAPES

    config = tiny(goals="shapes", actions=2, shapes=["line", "u"])
    assert config.shapes == ("line", "u") and type(config).from_dict(config.to_dict()) == config
    assert tiny().shapes == GOAL_SHAPES and tiny().to_dict()["shapes"] == list(GOAL_SHAPES)
    final = Run.create(tmp_path / "run", config).train()
    assert final["shapes"] == ["line", "u"] and final["goals"] == "shapes"
    with pytest.raises(ConfigError, match="shapes"):
        tiny(shapes=["line"])  # the goals are moves
    with pytest.raises(ConfigError, match="shapes"):
        tiny(goals="shapes", actions=2, shapes=["hook"])


def test_the_task_distributions_stay_put():
    """Every recorded number was measured on tasks drawn by this code: a change that redraws them (a move's
    node or target, a random walk's turns, a shape, a pose, the oversampling) fails here. Such a change keeps
    the old draw by default, or the recorded evaluations are measured anew."""
    from mjthread.tasks import fingerprint

    backend = make_backend("kinematic")
    drawn = {name: fingerprint(make_tasks(backend, 16, rng=np.random.default_rng(0), **kw)) for name, kw in
             (("one move", dict(moves=1)), ("two moves", dict(moves=2)), ("random", dict(moves=1, goals="random")),
              ("shapes", dict(moves=1, goals="shapes")))}
    assert drawn == {"one move": "a906e9e81729732a", "two moves": "391d68568e69bbaf", "random": "eabe7a28bda812db",
                     "shapes": "076f33809bb77e5c"}


def test_an_evaluation_records_its_tasks_fingerprint_and_verify_refuses_redrawn_tasks(tmp_path, capsys, monkeypatch):
    import json

    from evolve import load_policy
    from evolve.cli import main
    from evolve.scoring import stream
    from evolve.shelf import files
    from mjthread import tasks as module
    from mjthread.tasks import fingerprint

    policy = load_policy("improved-one-step-s0")
    result = policy.evaluate(tasks=8)
    drawn = make_tasks(policy.backend(), 8, moves=1, rng=stream(result["seed"], "final"))
    assert result["tasks_fingerprint"] == fingerprint(drawn)
    data = json.loads(files()["improved-one-step-s0"].read_text())
    data["evaluation"].update({k: result[k] for k in ("tasks", "policy", "tasks_fingerprint")})
    data["scores"], data["name"] = result["scores"], "fingerprinted-s0"
    (tmp_path / "fingerprinted-s0.json").write_text(json.dumps(data))
    monkeypatch.setenv("EVOLVE_SHELF", str(tmp_path))
    assert main(["verify", "fingerprinted-s0"]) == 0
    monkeypatch.setattr(module, "OVERSAMPLE", 1.5)  # a change that redraws the tasks
    assert main(["verify", "fingerprinted-s0"]) != 0
    assert "tasks drawn differ" in capsys.readouterr().err
