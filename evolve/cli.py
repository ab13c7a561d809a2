"""The `evolve` command line (also `python -m evolve`): train, evaluate, video, solve, figures, and
the shelf's policies, verify, shelve and compare; `evolve COMMAND --help` tells each one's options.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import signal
import sys
import threading
from pathlib import Path

import numpy as np

from evolve import arguments
from evolve.presets import CHECK_OPTIONS, ConfigError
from mjthread import validate
from mjthread.files import read_json

TRAIN_FLAGS = ("backend", "moves", "actions", "goals", "shapes", "generations", "population", "tasks", "seed", "device")


def train(args: argparse.Namespace) -> None:
    from mjthread.files import write_json

    run, extended = _resumed(args) if args.resume else (None, False)
    config, out = (run.config, run.folder) if args.resume else _new_config(args)
    executor = _executor(args, config)  # Ray's absence stops here, before any write
    try:
        if not args.resume:
            from evolve.run import Run

            run = Run.create(out, config)
        elif extended:
            write_json(run.folder / "config.json", run.config.to_dict())
        run.train(out=None if args.quiet else sys.stderr, executor=executor)
    finally:
        if executor is not None:
            executor.close()
    print(run.folder / "final.json")


def _resumed(args: argparse.Namespace):
    """The run in --out to continue, locked and checked whole, with --generations applied; and whether
    that extends it."""
    from evolve.run import Run, RunError, check_runnable, recorded_environment

    if args.out is None:
        raise ConfigError("--resume needs --out RUN, the folder of the run to continue")
    given = [f"--{name}" for name in TRAIN_FLAGS if getattr(args, name) is not None and name != "generations"]
    given += [flag for flag, value in (("--preset", args.preset), ("--config", args.config), ("--set", args.set)) if value]
    if given:
        raise ConfigError(f"--resume continues a run with its own config (only --generations may change); drop {', '.join(given)}")
    run = Run.open(args.out)
    run.lock()  # held through training: a second process on the folder stops here, before it reads anything
    state = run.checkpoint()  # a corrupt or foreign checkpoint, log or kernels file stops here, before anything is rewritten
    done = 0 if state is None else state["generation"]
    if state is None and (run.folder / "final.json").is_file():
        raise RunError(f"{run.folder / 'checkpoint.json'} is missing, but {run.folder} has finished (final.json): nothing to resume")
    run.log(done)
    run.check_kernels()
    generations = run.config.generations if args.generations is None else args.generations
    if done > generations:
        raise ConfigError(f"--generations {generations}: {run.folder} has already run {done} generations")
    if done == generations and (run.folder / "final.json").is_file():
        raise ConfigError(f"{run.folder} has finished its {done} generations (final.json); "
                          f"pass --generations N > {done} to extend it")
    check_runnable(run.config, starting=state is None)  # a started run holds its population
    recorded_environment(run.folder)
    return Run(run.folder, dataclasses.replace(run.config, generations=generations)), generations != run.config.generations


def _new_config(args: argparse.Namespace):
    """A new run's TrainConfig from the preset, the file, the flags and --set, validated once; and its folder."""
    from evolve.config import TrainConfig, assign, load_toml
    from evolve.presets import preset
    from evolve.run import check_runnable

    settings = preset(args.preset) if args.preset is not None else {}
    if args.config:
        settings.update(load_toml(args.config))
    settings.update({name: getattr(args, name) for name in TRAIN_FLAGS if getattr(args, name) is not None})
    where = str(args.config) if args.config else "options"
    for assignment in args.set or ():  # the merged settings are validated once, --set last
        assign(settings, assignment)
    try:
        config = TrainConfig.from_dict(settings, where=where)
        check_runnable(config)
    except ValueError as exc:  # ConfigError is one
        raise _blame(exc, args.set or [], where) from None
    return config, args.out or Path("runs") / f"{args.preset or 'train'}-{config.backend}-{config.moves}move-seed{config.seed}"


def _blame(error: Exception, assignments: list[str], where: str) -> ConfigError:
    """The config error `error`, named by the --set KEY=VALUE that caused it (the last one whose key
    the message names; else the error as it is)."""
    message = str(error).removeprefix(f"{where}: ")
    culprits = [a for a in assignments if a.partition("=")[0].strip().split(".")[-1] in message][-1:]
    if not culprits:
        return ConfigError(str(error))
    return ConfigError(f"--set {' '.join(culprits)}: {message}")


def _executor(args: argparse.Namespace, config):
    """The evaluation executor the flags ask for (None: the run's own, in this process)."""
    from evolve.executors import EvaluatorSpec, make_executor

    if args.executor == "local":
        if args.workers is not None or args.ray_address:
            raise ConfigError("--workers and --ray-address need --executor processes or ray")
        return None
    if args.ray_address and args.executor != "ray":
        raise ConfigError("--ray-address needs --executor ray")
    options = dict(config.backend_options)
    if config.backend == "mujoco":  # each worker's physics steps on its own threads (results do not depend on it)
        options["threads"] = args.threads
    spec = EvaluatorSpec(config.backend, options, config.resolution, config.device, config.policy_config,
                         threads=args.threads, actions=config.actions)
    return make_executor(args.executor, spec, workers=args.workers or os.cpu_count() or 1, address=args.ray_address,
                         timeout=args.chunk_timeout)


def _policy(args: argparse.Namespace):
    """The policy a command plays: a RUN folder's best, or `--policy` (a shelf name or a file)."""
    from evolve import shelf

    if (args.run is None) == (args.policy is None):
        raise ConfigError("give a RUN folder or --policy NAME_OR_FILE (`evolve policies` lists the shelf): one of the two")
    return shelf.from_run(args.run) if args.run is not None else shelf.load(args.policy)


def evaluate_command(args: argparse.Namespace) -> None:
    from evolve.scoring import format_evaluation

    policy = _checked_on(_policy(args), args)
    goals = args.goals or policy.evaluation.get("goals", policy.config.goals)
    if args.shapes is not None and goals != "shapes":
        raise ConfigError(f"--shapes: the tasks' goals are {goals}, not shapes; add --goals shapes")
    result = policy.evaluate(policy.backend(args.backend), tasks=args.tasks, seed=args.seed, moves=args.moves,
                             actions=args.actions, goals=args.goals, shapes=args.shapes)
    _print(json.dumps(result, indent=2) if args.json else format_evaluation(result))


def _checks_given(args: argparse.Namespace) -> dict:
    """The traced policy's options given on the command line (CHECK_OPTIONS)."""
    return {k: getattr(args, k) for k in CHECK_OPTIONS if getattr(args, k) is not None}


def _checked_on(policy, args: argparse.Namespace):
    """`policy` with the CHECK_OPTIONS given (a traced policy only)."""
    given = _checks_given(args)
    if not given:
        return policy
    if not policy.config.policy_config.checks:
        flags = " ".join(f"--{k} {v}" for k, v in given.items())
        raise ConfigError(f"{flags}: {policy.name} is not a traced policy; only the traced policy checks its moves on a model")
    return policy.checked_on(**given)


def video(args: argparse.Namespace) -> None:
    from evolve.scoring import config_evaluator
    from evolve.video import VideoLayout, policy_video
    from mjthread import make_tasks
    from mjthread.video import FORMATS

    if args.out.suffix.lower() not in FORMATS:
        raise ConfigError(f"--out {args.out}: the video file must end in {' or '.join(FORMATS)}")
    policy = _policy(args)
    backend = policy.backend(args.backend)
    moves = args.moves or policy.config.moves
    goals = args.goals or policy.config.goals
    actions = args.actions if args.actions is not None else policy.config.actions
    if goals != "moves" and not actions:
        raise ConfigError(f"--goals {goals}: these goals are not made by moves; give --actions K")
    layout = VideoLayout(panel=args.panel, fps=args.fps, frames_per_move=args.frames_per_move, hold=args.hold)
    layout.check(args.tasks, actions or moves, "--tasks, --actions or --moves, --panel, --frames-per-move, --hold")
    tasks = make_tasks(backend, args.tasks, moves=moves, rng=np.random.default_rng(args.seed), threshold=policy.config.threshold,
                       goals=goals, shapes=policy.config.shapes)
    _writable(args.out.parent)
    count = policy_video(args.out, policy.ensemble, config_evaluator(policy.config, backend, actions), tasks, layout)
    width, height = layout.size
    print(f"wrote {args.out}: {count} frames of {width}x{height} at {args.fps:g} fps, {args.tasks} {moves}-move tasks "
          f"on {backend.name} (seed {args.seed}) by {policy.name}")


@dataclasses.dataclass
class _Request:
    """What `evolve solve` plays: from the command line or from a record (`record`, to compare with)."""

    policy: object
    named: str
    checks: dict
    backend: object
    start: np.ndarray
    goal: np.ndarray
    actions: int
    seed: int
    specs: dict
    described: dict
    record: dict | None = None


def solve(args: argparse.Namespace) -> None:
    """One episode from --start to --goal (or the one a record holds), printed, filmed, recorded."""
    from evolve import solve as play
    from mjthread.video import FORMATS

    if args.out is not None and args.out.suffix.lower() not in FORMATS:
        raise ConfigError(f"--out {args.out}: the video file must end in {' or '.join(FORMATS)}")
    if args.record is not None and args.record.suffix.lower() != ".json":
        raise ConfigError(f"--record {args.record}: the episode record must be a .json file")
    asked = _replayed(args) if args.replay is not None else _asked(args)
    if args.out is not None:
        from evolve.video import SOLVE_VIDEO

        SOLVE_VIDEO.check(1, asked.actions, "--actions with --out")
    for path in (args.out, args.record):
        if path is not None:
            _writable(path.parent)
    policy, backend = asked.policy, asked.backend
    solution = play.solve(policy, backend, asked.start, asked.goal, actions=asked.actions, maps=args.out is not None, name=asked.named)
    if asked.record is not None:
        play.compare(asked.record, solution, args.replay)
    if args.record is not None:
        from mjthread.files import write_json

        options = policy.config.backend_options if backend.name == policy.config.backend else {}
        write_json(args.record, solution.to_record(specs=asked.specs, seed=asked.seed, limit=asked.actions,
                                                   digest=play.policy_digest(policy), options=options, checks=asked.checks))
    if args.out is not None:
        from evolve.video import solution_video

        solution_video(args.out, backend, solution, title=Path(asked.named).stem)
    _print(json.dumps(_solve_json(solution, asked.specs, asked.seed), indent=2) if args.json
           else _solve_text(solution, asked.described, asked.actions, args))


def _replayed(args: argparse.Namespace) -> _Request:
    """The episode --replay's record holds, checked to be this code's and this policy's."""
    from evolve import shelf, solve as play

    given = [f"--{k}" for k in ("policy", "start", "goal", "backend", "actions", "seed", *CHECK_OPTIONS) if getattr(args, k) is not None]
    if given:
        raise ConfigError(f"--replay plays the recorded policy, backend, start and goal; drop {', '.join(given)}")
    record = play.read_record(args.replay)
    checks = record.get("policy_checks", {})
    policy = shelf.load(record["policy"]).checked_on(**checks)
    play.check_replayable(record, args.replay, policy)
    specs = {"start": record["start_spec"], "goal": record["goal_spec"]}
    return _Request(policy, record["policy"], checks, policy.backend(record["backend"]), np.array(record["start"]),
                    np.array(record["goal"]), record["actions"], record["seed"], specs, dict(specs), record)


def _asked(args: argparse.Namespace) -> _Request:
    """The episode the command line asks for: --policy, --start, --goal and the rest."""
    from evolve import shelf, solve as play
    from mjthread.geometry import order_free_distance
    from mjthread.specs import make_thread

    missing = [f"--{k}" for k in ("policy", "start", "goal") if getattr(args, k) is None]
    if missing:
        raise ConfigError(f"solve needs {', '.join(missing)} (or --replay FILE)")
    policy = _checked_on(shelf.load(args.policy), args)
    backend = policy.backend(args.backend)
    seed = 0 if args.seed is None else args.seed
    rng = np.random.default_rng(seed)
    threads = {k: make_thread(getattr(args, k), backend, rng=rng, name=f"--{k}") for k in ("start", "goal")}
    if order_free_distance(threads["start"].state, threads["goal"].state) == 0:
        raise ConfigError("--start and --goal are the same thread: nothing to solve")
    specs = {"start": args.start, "goal": args.goal}
    return _Request(policy, args.policy, _checks_given(args), backend, threads["start"].state, threads["goal"].state,
                    10 if args.actions is None else args.actions, seed, specs,
                    {k: play.describe(threads[k], specs[k]) for k in specs})


def _solve_json(solution, specs: dict, seed: int) -> dict:
    return {"policy": solution.policy, "backend": solution.backend, **specs, "seed": seed, "score": "order-free",
            "actions": solution.steps(), "final": solution.final, "stopped": solution.stopped, "heuristic": solution.heuristic}


def _solve_text(solution, described: dict, actions: int, args) -> str:
    lines = [f"{solution.policy} on {solution.backend}: from {described['start']} to {described['goal']}, at most {actions} "
             f"actions; the score is order-free (0 solved, 1 unchanged)"]
    for k, (a, node, score) in enumerate(zip(solution.actions, solution.nodes, solution.scores)):
        grasp = f"node {node:2d}" if node >= 0 else "no node"
        lines.append(f"  action {k + 1:2d}  pick ({a.pick[0]:+.3f}, {a.pick[1]:+.3f}) {grasp}  "
                     f"place ({a.place[0]:+.3f}, {a.place[1]:+.3f})  score {score:.3f}")
    lines.append(f"the policy stopped after {len(solution.actions)} actions" if solution.stopped else f"all {actions} actions taken")
    lines.append(f"final score {solution.final:.3f} (the iterated heuristic on the same start and goal: {solution.heuristic:.3f})")
    lines += [f"wrote {path}" for path in (args.out, args.record) if path is not None]
    if args.replay is not None:
        lines.append(f"replayed {args.replay} bit-identically")
    return "\n".join(lines)


def figures(args: argparse.Namespace) -> None:
    from evolve import figures as fig
    from evolve.scoring import config_evaluator
    from mjthread import make_tasks
    from mjthread.files import write_bytes, write_image

    policy = _policy(args)
    out = args.out or (Path(args.run) / "figures" if args.run is not None else Path(f"figures-{policy.name}"))
    ensemble, config = policy.ensemble, policy.config
    curve = policy.provenance.get("curve", {})
    log = [{"generation": g, "best": b, "median": m} for g, (b, m) in enumerate(zip(curve.get("best", []), curve.get("median", [])))]
    backend = policy.backend(args.backend)
    rng = np.random.default_rng(args.seed)
    tasks = make_tasks(backend, 8, moves=config.moves, rng=rng, threshold=config.threshold)
    images = {"tasks.png": fig.tasks_figure(tasks),
              "outcomes.png": fig.outcomes_figure(ensemble, config_evaluator(config, backend), tasks.subset(slice(0, 6))),
              "kernels.png": fig.kernels_figure(ensemble, ensemble.architecture.kernel_size_at(config.resolution))}
    plots = {}
    if log:
        plots["learning.png"] = fig.learning_curve(log)
    if policy.scores.get("policy"):
        plots["scores.png"] = fig.score_distribution({**policy.evaluation, "scores": policy.scores})
    else:
        print(f"note: {policy.name} has no final evaluation yet (finish training first); skipped scores.png", file=sys.stderr)
    if policy.evaluation.get("policy", {}).get("per_action"):
        plots["actions.png"] = fig.actions_curve(policy.evaluation)
    _writable(out)  # every figure is made before the first is written
    for name, image in images.items():
        write_image(out / name, image)
    for name, png in plots.items():
        write_bytes(out / name, png)
    written = [*images, *plots]
    print(f"wrote {', '.join(written)} to {out}")


def policies(args: argparse.Namespace) -> None:
    from evolve import shelf

    entries = [p.summary() for p in shelf.policies()]
    if args.json:
        _print(json.dumps(entries, indent=2))
        return
    lines = [f"{'name':34s} {'trained':9s} {'backend':9s} moves actions goals   tasks  mean   heuristic"]
    lines += [f"{e['name']:34s} {e['trained_on']:9s} {e['backend']:9s} {e['moves']:5d} {e['actions']:7d} {e['goals']:7s}"
              f"{e['tasks']:5d}  {e['mean']:.3f}  {e['heuristic']:.3f}" for e in entries]
    _print("\n".join(lines + [f"{len(entries)} policies on the shelf ({', '.join(str(f) for f in shelf.folders())})"]))


def verify(args: argparse.Namespace) -> None:
    """Each policy on its recorded tasks against its recorded mean; with --seed, each group of seeds
    (NAME-sN) on fresh tasks of that seed against the group's recorded pooled mean."""
    import re

    from evolve import shelf

    chosen = [shelf.load(name) for name in args.names] if args.names else shelf.policies()
    unrecorded = [p.name for p in chosen if "policy" not in p.evaluation]
    if unrecorded:
        raise ConfigError(f"{', '.join(unrecorded)}: no recorded evaluation to verify")
    tolerance = args.tolerance or (0.01 if args.seed is None else 0.04)
    groups: dict[str, list] = {}
    redrawn = []
    for policy in chosen:
        e = policy.evaluation
        result = policy.evaluate(seed=args.seed)
        measured = result["policy"]["mean"]
        if args.seed is None and "tasks_fingerprint" in e and e["tasks_fingerprint"] != result["tasks_fingerprint"]:
            redrawn.append(policy.name)
        groups.setdefault(re.sub(r"-s\d+$", "", policy.name) if args.seed is not None else policy.name, []).append(
            (e["tasks"], e["policy"]["mean"], measured))
        _print(f"{policy.name:34s} {e['backend']:9s} {e['tasks']} tasks: recorded {e['policy']['mean']:.4f} (seed {e['seed']}), "
               f"measured {measured:.4f} (seed {e['seed'] if args.seed is None else args.seed})")
    missed = []
    for group, rows in groups.items():
        tasks = sum(n for n, _, _ in rows)
        recorded = sum(n * mean for n, mean, _ in rows) / tasks
        measured = sum(n * mean for n, _, mean in rows) / tasks
        if abs(measured - recorded) > tolerance:
            missed.append(f"{group} ({measured:.4f} against {recorded:.4f})")
        if args.seed is not None:
            _print(f"  {group}: {len(rows)} seeds pooled, recorded {recorded:.4f}, measured {measured:.4f} on seed {args.seed}")
    what = "groups" if args.seed is not None else "policies"
    if redrawn:
        raise Mismatch(f"{', '.join(redrawn)}: the tasks drawn differ from the recorded ones (their fingerprints differ: "
                       f"a change to the code redrew them), so the recorded means cannot be re-measured")
    if missed:
        raise Mismatch(f"{len(missed)} of {len(groups)} {what} missed by more than {tolerance:g}: {', '.join(missed)}")
    _print(f"all {len(groups)} {what} within {tolerance:g} of their recorded means")


def shelve(args: argparse.Namespace) -> None:
    from evolve import shelf

    out = args.out or next(iter(shelf.folders()[1:]), None)
    if out is None:
        raise ConfigError("--out: name the shelf folder to write into (or set EVOLVE_SHELF)")
    if args.results is not None and not isinstance(read_json(args.results, "--results "), dict):
        raise ConfigError(f"--results {args.results}: not a results file (a JSON object in results/)")
    name = Path(args.run).resolve().name if args.name is None else validate.file_name(args.name, "--name", ConfigError)
    policy = shelf.from_run(args.run, name=name, results=args.results)
    if not policy.evaluation:
        raise ConfigError(f"{args.run} has not finished training (no final.json): only evaluated policies go on a shelf")
    print(f"wrote {shelf.write(policy, out)}")  # the name is checked before the folder is made


def compare(args: argparse.Namespace) -> None:
    """The run's final evaluation beside a shelf policy's on the same tasks, and a GIF of the latter."""
    from evolve import shelf
    from evolve.scoring import config_evaluator, format_evaluation
    from evolve.video import VideoLayout, policy_video
    from mjthread import make_tasks
    from mjthread.video import FORMATS

    if args.video is not None and args.video.suffix.lower() not in FORMATS:
        raise ConfigError(f"--video {args.video}: the video file must end in {' or '.join(FORMATS)}")
    mine = shelf.from_run(args.run)  # every file of the run folder is checked
    final, config = mine.evaluation, mine.config
    if not final:
        raise ConfigError(f"{args.run} has not finished training (no final.json)")
    other, note = (shelf.load(args.policy), "chosen by --policy") if args.policy is not None else \
        (shelf.best(config.backend, config.moves, config.backend_options), f"the shelf's best trained on {config.backend}")
    if other is None:
        other = shelf.best("kinematic", config.moves, {})
        note = f"the shelf has no {config.backend}-trained policy yet: its best on the default kinematic thread"
    if other is None:
        raise ConfigError(f"the shelf has no policy for {config.moves}-move tasks; pass --policy NAME_OR_FILE")
    gif = args.video or Path(args.run) / f"shelf-{other.name}.gif"
    _writable(gif.parent)
    backend = mine.backend()
    actions, goals = final.get("actions", 0), final.get("goals", "moves")  # the run's own episodes and goals
    shapes = tuple(final.get("shapes", mine.config.shapes))
    theirs = other.evaluate(backend, tasks=final["tasks"], seed=final["seed"], moves=final["moves"], actions=actions,
                            goals=goals, shapes=shapes)["policy"]
    _print("\n".join([format_evaluation(final).replace("  policy       ", "  this run     ", 1),
                      f"  shelf policy  {theirs['mean']:.3f} +- {theirs['std']:.3f}  (median {theirs['median']:.3f})  "
                      f"the shelf's policy {other.name} ({note}; recorded {other.evaluation['policy']['mean']:.3f} "
                      f"on its own {other.evaluation['tasks']} tasks)"]))
    tasks = make_tasks(backend, 3, moves=final["moves"], rng=np.random.default_rng(0), threshold=other.config.threshold,
                       goals=goals, shapes=shapes)
    policy_video(gif, other.ensemble, config_evaluator(other.config, backend, actions), tasks,
                 VideoLayout(panel=160, frames_per_move=20, hold=6))
    print(f"wrote {gif}: {other.name} playing 3 tasks on {backend.name}")


def app(args: argparse.Namespace) -> None:
    """Serve the page until interrupted."""
    import importlib.util

    if importlib.util.find_spec("gradio") is None:
        raise ConfigError("the page needs Gradio: pip install 'mjthread[app]' (or make app)")
    from evolve.app import serve

    print(f"serving the page on http://{args.host}:{args.port} (Ctrl-C stops it)", flush=True)
    serve(args.host, args.port)


class Mismatch(Exception):
    """`evolve verify`: a policy missed its recorded mean (exit 1)."""


def _print(text: str) -> None:
    """Print to stdout; a reader that stops early (`| head`) ends the output quietly."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def _writable(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create output folder {folder}: {exc.strerror or exc}") from None
    if not os.access(folder, os.W_OK):
        raise ConfigError(f"output folder {folder} is not writable")


def parser() -> argparse.ArgumentParser:
    """The command line's grammar (`evolve.arguments`), each command calling its function here."""
    handlers = {"train": train, "evaluate": evaluate_command, "video": video, "solve": solve, "figures": figures,
                "policies": policies, "verify": verify, "shelve": shelve, "compare": compare, "app": app}
    return arguments.parser(handlers)


def main(argv: list[str] | None = None) -> int:
    try:
        args = parser().parse_args(argv)
    except SystemExit as exc:  # argparse: --help, --version, or a one-line usage error
        return exc.code if isinstance(exc.code, int) else 2
    # SIGTERM (kill, a scheduler's stop) unwinds like Ctrl-C: worker processes are stopped with their trainer
    previous = signal.signal(signal.SIGTERM, _interrupt) if threading.current_thread() is threading.main_thread() else None
    try:
        args.handler(args)
    except (ValueError, OSError, RuntimeError) as exc:  # ConfigError, RunError, PolicyError; RuntimeError: no offscreen GL
        print(f"evolve {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except Mismatch as exc:
        print(f"evolve {args.command}: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"evolve {args.command}: interrupted" + ("; resume with --resume" if args.command == "train" else ""), file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return 0


def _interrupt(signum, frame):
    raise KeyboardInterrupt


if __name__ == "__main__":
    sys.exit(main())
