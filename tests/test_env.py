import dm_env
import numpy as np
import pytest
from absl.testing import absltest
from dm_env import test_utils

from mjthread import ThreadEnv, make_backend, make_tasks, task_score
from mjthread.backends.mujoco_camera import rendering_problem
from mjthread.env import decode_action
from mjthread.geometry import SNAP_RADIUS, cell_to_point, point_to_cell


def pick_and_place_actions(env, count, seed=0, stop=0.0):
    """Actions that pick a random node of the current state and place it at a random point, as cells
    (the legacy integer form) or points with a stop flag set with probability `stop`."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        state = env.state if env.state is not None else np.zeros((env.backend.n_nodes, 2))
        node = state[rng.integers(len(state))]
        if not stop:
            yield np.array([*point_to_cell(node), *rng.integers(0, 48, 2)], dtype=np.int64)
        else:
            yield np.array([*node, *rng.uniform(-1, 1, 2), float(rng.uniform() < stop)])


class KinematicThreadEnvTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self):
        return ThreadEnv(make_backend("kinematic", n_nodes=12), moves=2, seed=0)

    def make_action_sequence(self):
        return pick_and_place_actions(self.environment, 12)


class GivenTasksThreadEnvTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self):
        backend = make_backend("kinematic", n_nodes=12)
        return ThreadEnv(backend, tasks=make_tasks(backend, 3, moves=1, rng=np.random.default_rng(0), goals="random"), actions=3)

    def make_action_sequence(self):
        return pick_and_place_actions(self.environment, 12, stop=0.2)


class ShapeGoalsThreadEnvTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self):
        return ThreadEnv(make_backend("kinematic", n_nodes=12), goals="shapes", actions=4, seed=1)

    def make_action_sequence(self):
        return pick_and_place_actions(self.environment, 12, stop=0.2)


class MujocoThreadEnvTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self):
        observation = "raster" if rendering_problem() else "render"
        return ThreadEnv(make_backend("mujoco", n_nodes=8, observation=observation), moves=1, actions=2, goals="random", seed=0)

    def make_action_sequence(self):
        return pick_and_place_actions(self.environment, 6, stop=0.2)


def test_episode_ends_after_its_moves_with_minus_the_task_score():
    env = ThreadEnv(make_backend("kinematic", n_nodes=12), moves=2, seed=3)
    first = env.reset()
    assert first.first() and set(first.observation) == {"current", "goal"}
    actions = pick_and_place_actions(env, 2, seed=1)
    middle = env.step(next(actions))
    assert middle.mid() and middle.reward == 0.0 and middle.discount == 1.0
    last = env.step(next(actions))
    assert last.last() and last.discount == 0.0
    assert last.reward == pytest.approx(-task_score(env.state, env.task.start[0], env.task.goal[0]))
    assert np.array_equal(last.observation["current"], env.backend.observe(env.state[None])[0])
    assert env.step(next(pick_and_place_actions(env, 1))).step_type is dm_env.StepType.FIRST


def test_picking_beside_the_thread_does_nothing_and_scores_minus_one():
    env = ThreadEnv("kinematic", moves=1, seed=4)
    env.reset()
    far = np.array([[r, c] for r in range(48) for c in range(48)])
    gaps = np.sqrt(((cell_to_point(far[:, 0], far[:, 1])[:, None] - env.state[None]) ** 2).sum(-1)).min(1)
    row, col = far[np.argmax(gaps)]
    step = env.step(np.array([row, col, 24, 24]))
    assert np.array_equal(env.state, env.task.start[0]) and step.reward == pytest.approx(-1.0)


def test_same_seed_same_episodes():
    runs = []
    for _ in range(2):
        env = ThreadEnv("kinematic", moves=1, seed=9)
        env.reset()
        runs.append((env.task.goal.copy(), env.step(np.array([10, 10, 30, 30])).reward))
    assert np.array_equal(runs[0][0], runs[1][0]) and runs[0][1] == runs[1][1]


def test_decode_snaps_to_the_nearest_node_within_the_radius():
    state = np.stack([cell_to_point(23, 23), cell_to_point(23, 25), cell_to_point(5, 5)])
    node, target, stop = decode_action([22, 25, 0, 47], state)
    assert node == 1 and np.allclose(target, cell_to_point(0, 47)) and not stop
    assert decode_action([*cell_to_point(22, 25), 0.5, -0.25, 0.0], state)[:2] == (1, pytest.approx([0.5, -0.25]))
    assert decode_action([*cell_to_point(22, 25), 0.5, 0.5, 1.0], state)[::2] == (-1, True)
    assert decode_action([23, 22, 0, 0], state)[0] == 0
    two_cells = 2 * 2.0 / 48
    assert two_cells < SNAP_RADIUS < 3 * 2.0 / 48
    assert decode_action([23, 27, 0, 0], state)[0] == 1  # two cells away: still snaps
    assert decode_action([23, 29, 0, 0], state)[0] == -1  # four cells away: nothing


@pytest.mark.parametrize("action", [[0, 0, 0], [0, 0, 0, 48], [-1, 0, 0, 0], [0.5, 0, 0, 0], [1.5, 0, 0, 0, 0.0],
                                    [np.nan, 0, 0, 0, 0.0], [0, 0, 0, 0, 0, 0]])
def test_bad_actions_name_the_action(action):
    env = ThreadEnv("kinematic", seed=0)
    env.reset()
    with pytest.raises(ValueError, match="action"):
        env.step(np.array(action))


@pytest.mark.parametrize("kwargs, name", [({"moves": 0}, "moves"), ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"),
                                          ({"actions": 0}, "actions"), ({"goals": "circle"}, "goals"), ({"tasks": 3}, "tasks")])
def test_bad_arguments_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ThreadEnv("kinematic", **kwargs)
