"""One episode from a user's start to a user's goal (`evolve solve`), its record and its replay.

`solve` plays a policy the way a user with a camera would: before each action it sees two rasters,
the thread now and the goal, and answers with a pick and a place (`Policy.episode`); the backend
snaps the pick onto the thread and applies the move. The episode ends when the policy stops or
after K actions. Goals a user gives are not made by moves from the start, so the score is
order-free. The iterated heuristic plays the same start and goal beside it.

A record (`Solution.to_record`, format `evolve.episode/1`) holds the specs, the start and goal,
every action and state and score, the policy (name and content digest), the backend and the
commit, sealed by a digest of its content; `replay` plays it again and checks every number.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np

from evolve.actors import Action
from evolve.baselines import closed_loop_baselines
from mjthread import Backend, Tasks, task_score
from mjthread.files import read_json
from mjthread.geometry import snap_pick
from mjthread.provenance import commit
from mjthread.specs import Thread

FORMAT = "evolve.episode/1"
"""Tag of an episode record."""
MAX_RECORD_BYTES = 64 * 2**20
"""The largest episode record read."""


class ReplayError(ValueError):
    """An episode record cannot be replayed, or replays otherwise; the message names the file."""


@dataclasses.dataclass(frozen=True)
class Solution:
    """One episode a policy played from a start to a goal."""

    policy: str
    """The policy's name or file, as given."""
    backend: str
    """The backend's name."""
    start: np.ndarray
    """The start, (n, 2)."""
    goal: np.ndarray
    """The goal, (n, 2)."""
    actions: list[Action]
    """The actions taken, in order (not the stop)."""
    nodes: np.ndarray
    """The node each action grasped, (k,) int64 (-1: the pick found no node)."""
    states: list[np.ndarray]
    """The thread before the first action and after each, k + 1 of (n, 2)."""
    scores: np.ndarray
    """The order-free task score after each action, (k,)."""
    stopped: bool
    """The policy stopped before its last action."""
    heuristic: float | None = None
    """The iterated heuristic's final score on the same start and goal, as many actions."""

    @property
    def final(self) -> float:
        """The episode's score: 1.0 (unchanged) when no action was taken."""
        return float(self.scores[-1]) if len(self.scores) else 1.0

    def steps(self, *, states: bool = False) -> list[dict]:
        """Each action as JSON: pick, place, their cells, the grasped node, the score after it (and the state)."""
        return [{"pick": a.pick.tolist(), "place": a.place.tolist(), "pick_cell": a.pick_cell.tolist(),
                 "place_cell": a.place_cell.tolist(), "node": int(node), "score": float(score),
                 **({"state": state.tolist()} if states else {})}
                for a, node, score, state in zip(self.actions, self.nodes, self.scores, self.states[1:])]

    def to_record(self, *, specs: dict, seed: int, limit: int, digest: str, options: dict, checks: dict | None = None) -> dict:
        """The episode as a JSON-ready record, sealed by the digest of its content; `checks`: the traced policy's
        options changed for the episode (`evolve.presets.CHECK_OPTIONS`, `Policy.checked_on`)."""
        record = {"format": FORMAT, "policy": self.policy, "policy_checks": checks or {}, "policy_digest": digest, "backend": self.backend,
                  "backend_options": options, "start_spec": specs["start"], "goal_spec": specs["goal"], "seed": seed,
                  "actions": limit, "score": "order-free", "start": self.start.tolist(), "goal": self.goal.tolist(),
                  "steps": self.steps(states=True), "stopped": self.stopped, "final": self.final, "heuristic": self.heuristic,
                  "commit": commit()}
        return {**record, "digest": _digest(record)}


def solve(policy, backend: Backend, start: np.ndarray, goal: np.ndarray, *, actions: int = 10, maps: bool = False,
          heuristic: bool = True, name: str | None = None, progress=None) -> Solution:
    """`policy` (an `evolve.Policy`) playing from `start` to `goal`, (n, 2) each, on `backend` for at most
    `actions` actions; `maps`: keep each action's maps (for a video); `heuristic`: also play the iterated
    heuristic on the same start and goal; `progress(done, actions)`, if given, is called after each action."""
    R = policy.config.resolution
    see = lambda state: backend.observe(state[None], R)[0]
    episode = policy.episode(see(goal), backend=backend)
    state, taken, nodes, states, scores = start, [], [], [start], []
    for _ in range(actions):
        action = episode.act(see(state), maps=maps)
        if action.stop:
            break
        node = int(snap_pick(state, action.pick))
        state = backend.apply(state[None], np.array([node]), action.place[None])[0]
        taken.append(action)
        nodes.append(node)
        states.append(state)
        scores.append(float(task_score(state, start, goal, order_free=True)))
        if progress is not None:
            progress(len(taken), actions)
    beside = None
    if heuristic:
        task = Tasks(start[None], goal[None], np.zeros((1, 0), np.int64), np.zeros((1, 0, 2)))
        steps = closed_loop_baselines(backend, task, actions=actions, seed=0, resolution=R,
                                      stop_below=policy.config.policy_config.stop_below)
        beside = float(steps["heuristic"][0, -1])
    return Solution(name or policy.name, backend.name, start, goal, taken, np.array(nodes, np.int64), states,
                    np.array(scores), len(taken) < actions, beside)


def policy_digest(policy) -> str:
    """A digest of everything a policy acts with (its ensemble and config)."""
    return hashlib.sha256(json.dumps([json.loads(policy.ensemble.to_json()), policy.config.to_dict()],
                                     sort_keys=True).encode()).hexdigest()


def read_record(path: str | Path) -> dict:
    """An episode record, checked to be whole and unedited (ReplayError naming the file otherwise)."""
    path = Path(path)
    if path.is_file() and path.stat().st_size > MAX_RECORD_BYTES:
        raise ReplayError(f"--replay {path}: larger than {MAX_RECORD_BYTES // 2**20} MiB, not an episode record")
    record = read_json(path, "--replay ", ReplayError)
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise ReplayError(f"--replay {path}: not an episode record (expected an object with format {FORMAT!r})")
    sealed = {k: v for k, v in record.items() if k != "digest"}
    if record.get("digest") != _digest(sealed):
        raise ReplayError(f"--replay {path}: its content does not match its digest (edited by hand?); record the episode again")
    return record


def check_replayable(record: dict, path, policy) -> None:
    """ReplayError unless `record` was made by this code and this policy."""
    now = commit()
    if record.get("commit") != now:
        raise ReplayError(f"--replay {path}: recorded at commit {record.get('commit')}, this is {now}; "
                          f"a replay is bit-identical only on the code that recorded it")
    if record.get("policy_digest") != policy_digest(policy):
        raise ReplayError(f"--replay {path}: policy {record['policy']} is not the one that played it (its ensemble or config differ)")


def compare(record: dict, solution: Solution, path) -> None:
    """ReplayError at the first number of `solution` that differs from the record's."""
    steps, replayed = record["steps"], solution.steps(states=True)
    if len(steps) != len(replayed) or record["stopped"] != solution.stopped:
        raise ReplayError(f"--replay {path}: replayed {len(replayed)} actions, the record holds {len(steps)}")
    differs = next((k for k, (a, b) in enumerate(zip(steps, replayed)) if a != b), None)
    if differs is not None:
        raise ReplayError(f"--replay {path}: action {differs + 1} differs from the record")
    if record["heuristic"] != solution.heuristic:
        raise ReplayError(f"--replay {path}: the heuristic's score differs from the record")


def describe(thread: Thread, spec: str) -> str:
    """What a spec became, for the output."""
    if thread.kind != "image":
        return spec
    line = thread.line
    length = f"{abs(line.length_ratio - 1):.0%} {'longer' if line.length_ratio > 1 else 'shorter'} than the thread"
    return f"{spec} (traced: fit error {line.fit_error:.3f}, {length})"


def _digest(record: dict) -> str:
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()
