"""The shelf: trained policies shipped with the project, one JSON file each (`evolve policies`).

A policy file (format `evolve.policy/1`, JSON only: opening one never executes code) holds the
ensemble (best.json's format), the full TrainConfig it was trained with, its provenance (commit,
CPUs, versions, command, training seconds, the results file it backs, the learning curve) and its
recorded evaluation (backend, moves, tasks, task seed, the policy's and each baseline's summary,
per-task scores of the policy and the heuristic). The shelf is this package's folder, then every
folder in EVOLVE_SHELF (os.pathsep-separated); a name found twice is the first one's.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import os
from pathlib import Path

import numpy as np

from evolve.actors import Action, Actor, Episode, make_actor, rasters
from evolve.config import TrainConfig
from evolve.ensemble import Ensemble, population_kernels
from evolve.paint import PaintCache
from evolve.run import Run, machines, recorded_environment
from evolve.scoring import SUMMARY_KEYS, config_backend, evaluate_ensemble
from mjthread import Backend, provenance as records, validate
from mjthread.files import read_json, write_text

FORMAT = "evolve.policy/1"
"""Tag of a policy file."""
HERE = Path(__file__).resolve().parent
"""The shipped shelf."""


class PolicyError(ValueError):
    """A policy name or file cannot be used; the message names it."""


@dataclasses.dataclass(frozen=True)
class Policy:
    """A trained policy with its training config, provenance and recorded evaluation."""

    name: str
    """Shelf name (or, for a run folder, the folder)."""
    config: TrainConfig
    """The config it was trained with."""
    ensemble: Ensemble
    """The evolved ensemble."""
    evaluation: dict
    """Recorded evaluation: backend, backend_options, moves, tasks, seed and SUMMARY_KEYS (empty: none)."""
    provenance: dict = dataclasses.field(default_factory=dict)
    """Commit, machines, training seconds, command, results file, curve."""
    scores: dict = dataclasses.field(default_factory=dict)
    """Per-task scores of the recorded evaluation: name -> (tasks,) list."""

    def __post_init__(self):
        object.__setattr__(self, "_actors", {})
        for name, kind in (("name", str), ("config", TrainConfig), ("ensemble", Ensemble), ("evaluation", dict), ("provenance", dict), ("scores", dict)):
            validate.instance(getattr(self, name), name, kind)
        validate.file_name(self.name, "name", PolicyError)  # commands turn it into file names (compare, figures)
        records.evaluation(self.evaluation, self.scores, SUMMARY_KEYS, prefix="evaluation.")
        records.check(self.provenance, "provenance")
        if self.evaluation.get("goals", "moves") != "moves" and not self.evaluation.get("actions"):  # replayed as recorded
            raise ValueError(f"evaluation.actions must be >= 1 for goals {self.evaluation['goals']!r} (not made by moves), got none")
        same = self.evaluation.get("backend", self.config.backend) == self.config.backend
        replayed = {"backend_options": self.config.backend_options if same else {}}  # what `backend()` builds
        validate.agrees({**replayed, **self.evaluation}, replayed, "config" if same else "the backend defaults", "evaluation.")

    def act(self, current, goal, *, backend: Backend | str | None = None, maps: bool = False) -> Action:
        """One action from two binary rasters, the thread now and the goal: (R, R) each, or (B, R, R) for a
        batch (uint8, bool or floats in [0, 1]); no node positions needed. One step with no memory (a stop
        rule that compares with the previous action needs `episode`). `backend` (a Backend or a name;
        default the recorded evaluation's): what a traced policy's checks predict with and how many nodes
        its traced lines hold. maps: also return the CNN's maps."""
        return self.episode(goal, backend=backend).act(current, maps=maps)

    def episode(self, goal, *, backend: Backend | str | None = None) -> Episode:
        """This policy acting towards `goal` (rasters as in `act`), remembering what its stop rule needs (and a
        tracking traced policy where its last move left the thread): call `.act(current)` once per action."""
        view = rasters(goal, "goal")
        return Episode(self._actor(view.shape[-1], backend), view)

    def agent(self, *, backend: Backend | str | None = None):
        """`agent(timestep) -> action` for `mjthread.ThreadEnv`: a new episode at each first timestep, then
        one action per step, [pick_x, pick_y, place_x, place_y, stop] (float64 (5,)). Pass the env's
        backend (`env.backend`) for a traced policy that checks on the world itself (model "world")."""
        episode = None

        def agent(timestep) -> np.ndarray:
            nonlocal episode
            observation = timestep.observation
            if episode is None or timestep.first():
                episode = self.episode(observation["goal"], backend=backend)
            action = episode.act(observation["current"])
            return np.array([*action.pick, *action.place, float(action.stop)])

        return agent

    def _actor(self, resolution: int, backend) -> Actor:
        """This policy's actor at `resolution` on `backend` (painted once per resolution and backend)."""
        key = (resolution, backend if isinstance(backend, (str, type(None))) else id(backend))
        if key not in self._actors:
            if backend is None or isinstance(backend, str):
                backend = self.backend(backend) if self.config.policy_config.checks else None
            elif not isinstance(backend, Backend):
                raise ValueError(f"backend must be a Backend or a backend name, got {backend!r}")
            size = self.ensemble.architecture.kernel_size_at(resolution)
            kernels = population_kernels([self.ensemble], size, PaintCache(), device=self.config.device)
            self._actors[key] = make_actor(kernels, self.config.policy_config, backend, device=self.config.device)
        return self._actors[key]

    def checked_on(self, model: str | None = None, margin: float | None = None, checks: int | None = None,
                   verify: int | None = None, lookahead: int | None = None, track: bool | None = None,
                   smooth: int | None = None) -> "Policy":
        """This traced policy with its checks predicting on `model`, acting above `margin`, checking its `checks` best
        cells each way round and its `verify` best moves again on the world, valuing its `lookahead` best by their
        best second move, tracking the thread (`track`) and tracing with `smooth` passes (`PolicyConfig`), where given;
        ValueError naming a bad one."""
        given = (("model", model), ("margin", margin), ("checks", checks), ("verify", verify), ("lookahead", lookahead),
                 ("track", track), ("smooth", smooth))
        changes = {k: v for k, v in given if v is not None}
        config = dataclasses.replace(self.config, policy={**self.config.policy, **changes})  # checked there
        return dataclasses.replace(self, config=config)

    def backend(self, name: str | None = None) -> Backend:
        """The backend of the recorded evaluation (else the training one), or another one by name."""
        return config_backend(self.config, name or self.evaluation.get("backend"))

    def evaluate(self, backend: Backend | None = None, *, tasks: int | None = None, seed: int | None = None,
                 moves: int | None = None, actions: int | None = None, goals: str | None = None,
                 shapes: tuple[str, ...] | None = None) -> dict:
        """`evolve.scoring.evaluate_ensemble` of this policy; by default on its recorded tasks (backend, count,
        seed, moves, actions, goals, shapes), so that `policy.evaluate()["policy"]["mean"]` re-measures
        its recorded mean."""
        recorded = self.evaluation
        return evaluate_ensemble(self.config, self.ensemble, backend or self.backend(),
                        tasks=recorded.get("tasks", self.config.eval_tasks) if tasks is None else tasks,
                        seed=recorded.get("seed", self.config.seed) if seed is None else seed,
                        moves=recorded.get("moves") if moves is None else moves,
                        actions=recorded.get("actions", self.config.actions) if actions is None else actions,
                        goals=recorded.get("goals", self.config.goals) if goals is None else goals,
                        shapes=tuple(recorded.get("shapes", self.config.shapes)) if shapes is None else shapes)

    def summary(self) -> dict:
        """The `evolve policies --json` entry."""
        e = self.evaluation
        return {"name": self.name, "backend": e.get("backend"), "moves": e.get("moves"), "actions": e.get("actions", e.get("moves")),
                "goals": e.get("goals", "moves"), "tasks": e.get("tasks"),
                "seed": e.get("seed"), "mean": e.get("policy", {}).get("mean"),
                "std": e.get("policy", {}).get("std"), "heuristic": e.get("heuristic", {}).get("mean"),
                "trained_on": self.config.backend, "results": self.provenance.get("results")}

    def to_dict(self) -> dict:
        return {"format": FORMAT, "name": self.name, "ensemble": json.loads(self.ensemble.to_json()),
                "config": self.config.to_dict(), "provenance": self.provenance, "evaluation": self.evaluation,
                "scores": self.scores}

    @classmethod
    def from_dict(cls, data, where: str) -> "Policy":
        """Inverse of `to_dict`; anything wrong raises PolicyError naming `where`."""
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise PolicyError(f"{where}: not a policy file (expected an object with format {FORMAT!r})")
        missing = [k for k in ("name", "ensemble", "config", "evaluation") if k not in data]
        if missing:
            raise PolicyError(f"{where}: policy file lacks {', '.join(missing)}")
        try:
            config = TrainConfig.from_dict(data["config"], where="config")
            ensemble = Ensemble.from_dict(data["ensemble"])
            policy = cls(data["name"], config, ensemble, data["evaluation"], data.get("provenance", {}), data.get("scores", {}))
        except ValueError as exc:
            raise PolicyError(f"{where}: {exc}") from None
        check_network(config, ensemble, where)
        return policy


def check_network(config: TrainConfig, ensemble: Ensemble, where: str) -> None:
    """PolicyError unless `ensemble` is the network `config` trains (layers and kernel size)."""
    if ensemble.architecture != config.architecture:
        raise PolicyError(f"{where}: the ensemble paints layers {[list(layer) for layer in ensemble.architecture.layers]}, "
                          f"kernel {ensemble.architecture.kernel_size}, but its config trains layers "
                          f"{[list(layer) for layer in config.layers]}, kernel {config.kernel_size}")


def folders() -> list[Path]:
    """The shelf folders: the shipped one, then those of EVOLVE_SHELF."""
    extra = [Path(p) for p in os.environ.get("EVOLVE_SHELF", "").split(os.pathsep) if p]
    files = [p for p in extra if p.exists() and not p.is_dir()]
    if files:
        raise PolicyError(f"shelf folder {files[0]} (in EVOLVE_SHELF) is a file")
    return [HERE, *extra]


def files() -> dict[str, Path]:
    """Every policy name on the shelf -> its file (the first folder holding the name wins)."""
    found = {}
    for folder in folders():
        for path in sorted(folder.glob("*.json")) if folder.is_dir() else ():
            found.setdefault(path.stem, path)
    return found


def policies() -> list[Policy]:
    """Every policy on the shelf, by name."""
    return [read(path, shelf=True) for _, path in sorted(files().items())]


def read(path: str | Path, shelf: bool = False) -> Policy:
    """The policy in a policy file; a `shelf` file must be named after its policy (NAME.json)."""
    policy = Policy.from_dict(read_json(path, "policy file ", PolicyError), str(path))
    if shelf and policy.name != Path(path).stem:
        raise PolicyError(f"{path}: the shelf file of policy {policy.name!r} must be named {policy.name}.json")
    return policy


def load(name_or_path: str | Path) -> Policy:
    """A policy by shelf name, or from a policy file, a run folder or a run's best.json."""
    if not isinstance(name_or_path, (str, os.PathLike)) or not str(name_or_path):
        raise PolicyError(f"--policy {name_or_path!r}: give a shelf name or a file (`evolve policies` lists the shelf)")
    text = str(name_or_path)
    path = Path(text)
    if path.is_dir() or path.name == "best.json":
        return from_run(path.parent if path.name == "best.json" else path)
    if path.suffix.lower() == ".json" or os.sep in text:
        return read(path)
    shelf = files()
    if text in shelf:
        return read(shelf[text], shelf=True)
    close = difflib.get_close_matches(text, list(shelf), n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(close)}?" if close else "; `evolve policies` lists the shelf"
    raise PolicyError(f"--policy {text!r}: no such policy on the shelf{hint}")


def from_run(folder: str | Path, name: str | None = None, results: str | None = None) -> Policy:
    """The policy of a run folder: its best.json, config and, once trained, final.json as the
    recorded evaluation; `results`: the results file it backs (for the provenance)."""
    run = Run.open(folder)
    ensemble = run.best()
    check_network(run.config, ensemble, str(run.folder / "best.json"))
    final = run.final()
    evaluation, scores = {}, {}
    if final is not None:
        options = run.config.backend_options if final["backend"] == run.config.backend else {}
        evaluation = {"backend": final["backend"], "backend_options": options, "moves": final["moves"],
                      **{k: final[k] for k in ("actions", "goals", "shapes", "score") if k in final},
                      "tasks": final["tasks"], "seed": final.get("seed", run.config.seed),
                      **{k: final[k] for k in SUMMARY_KEYS if k in final},
                      **({"no_manipulation": final["no_manipulation"]} if "no_manipulation" in final else {})}
        scores = {k: [round(v, 6) for v in final["scores"][k]] for k in ("policy", "heuristic") if k in final["scores"]}
    state = run.checkpoint()
    log = run.log(state["generation"] if state else None)
    run.check_kernels()
    environment = recorded_environment(run.folder)
    provenance = {
        "run": run.folder.name, "commit": environment.get("git_commit"), "machines": machines(run.folder),
        "torch_threads": environment.get("torch_threads"), "command": environment.get("command"),
        "versions": {k: environment.get(k) for k in ("mjthread", "python", "numpy", "torch", "mujoco", "dm_control")},
        "training_seconds": (final or {}).get("training_seconds"), "results": results,
        "curve": {"best": [round(e["best"], 4) for e in log], "median": [round(e["median"], 4) for e in log]},
    }
    return Policy(run.folder.name if name is None else name, run.config, ensemble, evaluation, provenance, scores)


def write(policy: Policy, folder: str | Path) -> Path:
    """Write `policy` to FOLDER/NAME.json atomically (compact JSON, one line); returns the path. A name
    of the shipped shelf is refused outside it: the shipped policy would always be found first."""
    path = Path(folder) / f"{validate.file_name(policy.name, '--name', PolicyError)}.json"
    if (HERE / path.name).is_file() and Path(folder).resolve() != HERE:
        raise PolicyError(f"--name {policy.name!r} is a shipped policy's name, which `--policy {policy.name}` would always "
                          f"find first; choose another name")
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, json.dumps(policy.to_dict(), separators=(",", ":")) + "\n")
    return path


def best(backend: str, moves: int, options: dict | None = None) -> Policy | None:
    """The shelf policy with the lowest recorded mean among those trained on `backend` (with
    these backend options, when given) and recorded on `moves`-move tasks there, one action per
    move (None: the shelf has none)."""
    fits = [p for p in policies() if p.config.backend == backend and p.evaluation.get("backend") == backend
            and p.evaluation.get("moves") == moves and "policy" in p.evaluation and not p.evaluation.get("actions")
            and (options is None or p.config.backend_options == options)]
    return min(fits, key=lambda p: p.evaluation["policy"]["mean"], default=None)
