"""The `evolve` command line (also `python -m evolve`).

    evolve train [--preset quick] [--backend kinematic] [--moves 1] [--generations 200] ...
    evolve evaluate RUN [--tasks 512] [--backend ...] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from evolve.config import PRESETS, ConfigError, TrainConfig, load_toml, preset
from evolve.run import Run, RunError, format_evaluation
from mjthread import BACKENDS

TRAIN_FLAGS = ("backend", "moves", "generations", "population", "tasks", "seed")


def train(args: argparse.Namespace) -> None:
    if args.resume:
        if args.out is None:
            raise ConfigError("--resume needs --out RUN, the folder of the run to continue")
        given = [f"--{name}" for name in TRAIN_FLAGS if getattr(args, name) is not None and name != "generations"]
        if given or args.preset or args.config:
            raise ConfigError(f"--resume continues a run with its own config; drop {', '.join(given + ['--preset/--config'][:1])}")
        run = Run.open(args.out)
        if args.generations is not None:
            run = Run(run.folder, _replace(run.config, generations=args.generations))
            _rewrite_config(run)
    else:
        settings = preset(args.preset) if args.preset else {}
        if args.config:
            settings.update(load_toml(args.config))
        settings.update({name: getattr(args, name) for name in TRAIN_FLAGS if getattr(args, name) is not None})
        config = TrainConfig.from_dict(settings, where=str(args.config) if args.config else "options")
        out = args.out or Path("runs") / f"{args.preset or 'train'}-{config.backend}-{config.moves}move-seed{config.seed}"
        run = Run.create(out, config)
    run.train(out=None if args.quiet else sys.stderr)
    print(run.folder / "final.json")


def evaluate(args: argparse.Namespace) -> None:
    run = Run.open(args.run)
    backend = run.backend(args.backend)
    result = run.evaluate(run.best(), backend, tasks=args.tasks, seed=run.config.seed if args.seed is None else args.seed)
    print(json.dumps(result, indent=2) if args.json else format_evaluation(result))


def _replace(config: TrainConfig, **changes) -> TrainConfig:
    data = config.to_dict()
    data.update(changes)
    return TrainConfig.from_dict(data)


def _rewrite_config(run: Run) -> None:
    from mjthread.files import write_json

    state_path = run.folder / "checkpoint.json"
    if state_path.exists():
        data = json.loads(state_path.read_text())
        data["config"] = run.config.to_dict()
        write_json(state_path, data)
    write_json(run.folder / "config.json", run.config.to_dict())


def positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def non_negative(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="evolve", description="Evolve CPPN-CNN policies for thread manipulation.")
    sub = p.add_subparsers(dest="command", required=True)

    t = sub.add_parser("train", help="evolve a policy; writes a run folder")
    t.add_argument("--preset", help=f"starting settings: {', '.join(PRESETS)}")
    t.add_argument("--config", type=Path, help="TOML file of settings (keys as in evolve.config.TrainConfig)")
    t.add_argument("--backend", choices=sorted(BACKENDS), help="thread simulator (default kinematic)")
    t.add_argument("--moves", type=positive, help="moves per task: 1 (one-step) or 2 (two-step)")
    t.add_argument("--generations", type=positive, help="generations to evolve (default 200)")
    t.add_argument("--population", type=positive, help="individuals per generation (default 64)")
    t.add_argument("--tasks", type=positive, help="tasks per generation (default 64 one-step, 32 two-step)")
    t.add_argument("--seed", type=non_negative, help="random seed (default 0)")
    t.add_argument("--out", type=Path, help="run folder (default runs/PRESET-BACKEND-NmoveS-seedS)")
    t.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    t.add_argument("--quiet", action="store_true", help="no progress output")
    t.set_defaults(handler=train)

    e = sub.add_parser("evaluate", help="score a run's best policy on fresh tasks, with baselines")
    e.add_argument("run", type=Path, help="run folder")
    e.add_argument("--tasks", type=positive, default=512, help="fresh tasks (default 512)")
    e.add_argument("--backend", choices=sorted(BACKENDS), help="evaluate on this backend (default: the run's)")
    e.add_argument("--seed", type=non_negative, help="seed of the tasks (default: the run's, as in final.json)")
    e.add_argument("--json", action="store_true", help="print JSON instead of a table")
    e.set_defaults(handler=evaluate)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        args.handler(args)
    except (ConfigError, RunError, ValueError, OSError) as exc:
        print(f"evolve {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"evolve {args.command}: interrupted; resume with --resume", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
