"""The grammar of the `evolve` command line: each command's arguments, their types and help."""

from __future__ import annotations

import argparse
from pathlib import Path

from evolve.presets import EXECUTORS, MIN_TIMEOUT, PRESETS
from mjthread import BACKENDS
from mjthread.cli import OneLineParser, bounded_float, bounded_int, output_path, positive_float, ray_address, text
from mjthread.models import PREDICTORS
from mjthread.provenance import version
from mjthread.shapes import GOAL_SHAPES, check_shapes
from mjthread.tasks import GOALS
from mjthread.video import FPS


def shape_names(text: str) -> tuple[str, ...]:
    """An argparse type: distinct shape names, comma-separated (`mjthread.shapes.check_shapes`)."""
    try:
        return check_shapes(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


positive = bounded_int(1, 10**7)
eval_tasks = bounded_int(1, 100_000)
"""--tasks of evaluate: fresh evaluation tasks (beyond 100,000 one evaluation would take hours)."""
video_tasks = bounded_int(1, 1000)
"""--tasks of video: tasks shown."""
frames = bounded_int(1, 1000)
pixels = bounded_int(16, 2048)
non_negative = bounded_int(0, 2**63 - 1)


def _source(command: argparse.ArgumentParser) -> None:
    """The policy a command plays: RUN or --policy."""
    command.add_argument("run", type=Path, nargs="?", help="run folder (or --policy)")
    command.add_argument("--policy", metavar="NAME_OR_FILE",
                         help="a shelf policy by name (`evolve policies`), a policy file, or a run's best.json, instead of RUN")


def _check_flags(command: argparse.ArgumentParser) -> None:
    """A traced policy's options for one evaluation or episode (`_checks_given`)."""
    command.add_argument("--model", choices=PREDICTORS, help="a traced policy's checks predict with this model "
                         "(kinematic, world: the backend itself, or a fitted model; default the policy's)")
    command.add_argument("--margin", type=bounded_float(0.0, 1.0), help="a traced policy acts only where a checked move is predicted "
                         "to gain more than this (mean point distance; default the policy's, 0)")
    command.add_argument("--checks", type=bounded_int(1, 64), help="a traced policy checks its this many best thread cells each "
                         "way round (default the policy's)")
    command.add_argument("--verify", type=bounded_int(0, 128), help="a traced policy checks this many of its best moves again "
                         "on the backend itself and takes the best there (default the policy's, 0: none)")
    command.add_argument("--lookahead", type=bounded_int(0, 128), help="a traced policy values this many of its best moves by "
                         "the best second move after them (default the policy's, 0: none)")
    command.add_argument("--track", action="store_const", const=True, help="a traced policy starts each check after its first "
                         "action from where its last check predicted the thread went, fitted to the raster (default the policy's)")
    command.add_argument("--smooth", type=bounded_int(0, 64), help="a traced policy smooths the traced walk this many times "
                         "before resampling it into a line (default the policy's, 0: none)")


def parser(handlers: dict) -> argparse.ArgumentParser:
    """`evolve`'s parser; `handlers`: each command's function by name (`evolve.cli.parser` gives them)."""
    p = OneLineParser(prog="evolve", description="Evolve CPPN-CNN policies for thread manipulation.")
    p.add_argument("--version", action="version", version=f"evolve (mjthread) {version('mjthread') or 'unknown (not installed)'}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for add in (_train_parser, _evaluate_parser, _video_parser, _solve_parser, _figures_parser, _shelf_parsers, _app_parser):
        add(sub, handlers)
    return p


def _train_parser(sub, handlers: dict) -> None:
    t = sub.add_parser("train", help="evolve a policy; writes a run folder")
    t.add_argument("--preset", help=f"starting settings: {', '.join(PRESETS)}")
    t.add_argument("--config", type=Path, help="TOML file of settings (keys as in evolve.config.TrainConfig), or a run's config.json")
    t.add_argument("--backend", choices=sorted(BACKENDS), help="thread simulator (default mujoco; the paper-* presets use kinematic)")
    t.add_argument("--moves", type=positive, help="moves per task: 1 (one-step) or 2 (two-step)")
    t.add_argument("--actions", type=bounded_int(0, 1000), help="actions per episode, closed loop (default: as many as moves)")
    t.add_argument("--goals", choices=GOALS, help="goals of the tasks: moves from the start (default), random or shapes")
    t.add_argument("--shapes", type=shape_names, help=f"with shape goals: the shapes drawn, comma-separated, one alone allowed "
                   f"(default {','.join(GOAL_SHAPES)})")
    t.add_argument("--generations", type=positive, help="generations to evolve (default 200)")
    t.add_argument("--population", type=positive, help="individuals per generation (default 64)")
    t.add_argument("--tasks", type=positive, help="tasks per generation (default 64 one-step, 32 two-step)")
    t.add_argument("--seed", type=non_negative, help="random seed (default 0)")
    t.add_argument("--device", help="torch device of painting and the CNN: cpu (default) or cuda")
    t.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override any config field, e.g. --set mutation_rate=0.1 --set policy.pick_on_thread=true "
                        "--set backend_options.n_nodes=16 (TOML values; applied after the preset, file and flags)")
    t.add_argument("--out", type=output_path, help="run folder (default runs/PRESET-BACKEND-NmoveS-seedS)")
    t.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    t.add_argument("--quiet", action="store_true", help="no progress output")
    t.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="where generations are evaluated: here (local, default), a pool of local worker processes, or Ray")
    t.add_argument("--workers", type=positive, help="worker processes or Ray workers (default: one per CPU)")
    t.add_argument("--threads", type=positive, default=1, help="torch threads per worker (default 1)")
    t.add_argument("--ray-address", type=ray_address, help="a running Ray cluster: auto or HOST:PORT (default: start a local Ray)")
    t.add_argument("--chunk-timeout", type=bounded_float(MIN_TIMEOUT, 1e7), default=600.0,
                   help=f"seconds before a worker's chunk is retried, at least {MIN_TIMEOUT:g} (default 600)")
    t.set_defaults(handler=handlers["train"])


def _evaluate_parser(sub, handlers: dict) -> None:
    e = sub.add_parser("evaluate", help="score a run's best policy on fresh tasks, with baselines")
    _source(e)
    e.add_argument("--tasks", type=eval_tasks, help="fresh evaluation tasks, at most 100,000 (default: as many as the recorded evaluation, else 512)")
    e.add_argument("--backend", choices=sorted(BACKENDS), help="evaluate on this backend (default: the run's)")
    e.add_argument("--seed", type=non_negative, help="seed of the tasks (default: that of the recorded evaluation, final.json's)")
    e.add_argument("--moves", type=bounded_int(1, 100), help="moves per task, at most 100 (default: the run's; e.g. a one-step policy on two-step tasks)")
    e.add_argument("--actions", type=bounded_int(0, 1000), help="actions per episode, closed loop (default: the policy's)")
    e.add_argument("--goals", choices=GOALS, help="goals of the tasks: moves, random or shapes (default: the policy's)")
    e.add_argument("--shapes", type=shape_names, help=f"with shape goals: the shapes drawn, comma-separated, one alone allowed "
                   f"(default: the recorded ones, else {','.join(GOAL_SHAPES)})")
    _check_flags(e)
    e.add_argument("--json", action="store_true", help="print JSON instead of a table")
    e.set_defaults(handler=handlers["evaluate"])


def _video_parser(sub, handlers: dict) -> None:
    v = sub.add_parser("video", help="MP4 or GIF of a run's best policy solving tasks")
    _source(v)
    v.add_argument("--backend", choices=sorted(BACKENDS), help="simulate on this backend (default: the run's)")
    v.add_argument("--tasks", type=video_tasks, default=3, help="fresh tasks to show, at most 1000 (default 3)")
    v.add_argument("--moves", type=bounded_int(1, 100), help="moves per task, at most 100 (default: the run's)")
    v.add_argument("--actions", type=bounded_int(0, 1000), help="actions per episode, closed loop (default: the policy's)")
    v.add_argument("--goals", choices=GOALS, help="goals of the tasks: moves, random or shapes (default: the policy's)")
    v.add_argument("--seed", type=non_negative, default=0, help="seed of the tasks (default 0)")
    v.add_argument("--out", type=output_path, default=Path("policy.mp4"), help="output .mp4 or .gif (default policy.mp4)")
    v.add_argument("--panel", type=pixels, default=240, help="pixels per panel side, 16..2048 (default 240)")
    v.add_argument("--fps", type=bounded_float(*FPS), default=20.0, help=f"frames per second, {FPS[0]:g}..{FPS[1]:g} (default 20)")
    v.add_argument("--frames-per-move", type=frames, default=30, help="frames per manipulation, at most 1000 (default 30)")
    v.add_argument("--hold", type=frames, default=10, help="frames on each task's start and end, at most 1000 (default 10)")
    v.set_defaults(handler=handlers["video"])


def _solve_parser(sub, handlers: dict) -> None:
    o = sub.add_parser("solve", help="play one episode of a policy from your start to your goal (a shape, a state file, a drawing)")
    o.add_argument("--policy", metavar="NAME_OR_FILE", help="a shelf policy by name (`evolve policies`), a policy file, or a run's best.json")
    o.add_argument("--start", metavar="SPEC", help="random, shape:NAME[@x,y,degrees], FILE.json or FILE.npy (an (n, 2) state), or FILE.png/.jpg (a drawn line)")
    o.add_argument("--goal", metavar="SPEC", help="as --start; a drawn goal is scored on its traced line")
    o.add_argument("--backend", choices=sorted(BACKENDS), help="simulate on this backend (default: the policy's recorded one)")
    o.add_argument("--actions", type=bounded_int(1, 1000), help="most actions, at most 1000 (default 10)")
    o.add_argument("--seed", type=non_negative, help="seed of random starts and goals and random shape poses (default 0)")
    _check_flags(o)
    o.add_argument("--out", type=output_path, help="a video of the episode, .mp4 or .gif")
    o.add_argument("--json", action="store_true", help="print JSON instead of text")
    o.add_argument("--record", type=output_path, help="write the episode (specs, states, actions, scores, policy, commit) to this .json")
    o.add_argument("--replay", type=Path, help="play a recorded episode again and check it bit-identically")
    o.set_defaults(handler=handlers["solve"])


def _figures_parser(sub, handlers: dict) -> None:
    f = sub.add_parser("figures", help="PNG figures of a run: tasks, outcomes, kernels, learning curve, scores")
    _source(f)
    f.add_argument("--out", type=output_path, help="output folder (default RUN/figures)")
    f.add_argument("--backend", choices=sorted(BACKENDS), help="simulate on this backend (default: the run's)")
    f.add_argument("--seed", type=non_negative, default=0, help="seed of the example tasks (default 0)")
    f.set_defaults(handler=handlers["figures"])


def _shelf_parsers(sub, handlers: dict) -> None:
    s = sub.add_parser("policies", help="list the shelf: the trained policies shipped with mjthread (and EVOLVE_SHELF's)")
    s.add_argument("--json", action="store_true", help="print a JSON list instead of a table")
    s.set_defaults(handler=handlers["policies"])
    r = sub.add_parser("verify", help="re-evaluate shelf policies on their recorded tasks; exit 1 if one misses")
    r.add_argument("names", nargs="*", metavar="NAME", help="policies to check (default: the whole shelf)")
    r.add_argument("--seed", type=non_negative, help="re-evaluate on fresh tasks of this seed instead, pooled per group of seeds (NAME-sN)")
    r.add_argument("--tolerance", type=positive_float, help="largest allowed |measured - recorded| mean (default 0.01; 0.04 with --seed)")
    r.set_defaults(handler=handlers["verify"])
    h = sub.add_parser("shelve", help="put a finished run's policy on a shelf folder (a policy file NAME.json)")
    h.add_argument("run", type=Path, help="finished run folder")
    h.add_argument("--name", type=text, help="policy name (default: the run folder's name)")
    h.add_argument("--out", type=Path, help="shelf folder (default: the first of EVOLVE_SHELF)")
    h.add_argument("--results", help="the results file the policy's number appears in (recorded as provenance)")
    h.set_defaults(handler=handlers["shelve"])
    c = sub.add_parser("compare", help="a finished run beside the shelf's best policy for its backend and moves, on the same tasks")
    c.add_argument("run", type=Path, help="finished run folder")
    c.add_argument("--policy", metavar="NAME_OR_FILE", help="the shelf policy to compare with (default: the best for the run's backend and moves)")
    c.add_argument("--video", type=Path, help="GIF of the shelf policy playing (default RUN/shelf-NAME.gif)")
    c.set_defaults(handler=handlers["compare"])


def _app_parser(sub, handlers: dict) -> None:
    a = sub.add_parser("app", help="a local page to draw a goal and watch a shelf policy reach it (needs mjthread[app])")
    a.add_argument("--host", type=text, default="127.0.0.1", help="address to bind (default 127.0.0.1: this machine only)")
    a.add_argument("--port", type=bounded_int(1, 65535), default=7860, help="port (default 7860)")
    a.set_defaults(handler=handlers["app"])
