"""Goals drawn as pictures: shelf policies reaching one-stroke line drawings from random starts.

    python -m lab.drawn [--drawings 64] [--policies NAME[:MODEL] ...] [--backend kinematic|mujoco] [--out FILE]
    python -m lab.drawn --example docs/drawn-goal.png   # one drawing of an S, as the README's example

Each drawing is a goal as a user would hand it over: a picture of one stroke, in an image whose
side is drawn log-uniformly from 64 to 4096 pixels, the stroke 0.4-2% of the side wide, its line a
random thread or a named shape at a random pose, stretched by 0.9-1.1 and shaken by a smooth hand
tremor (about 0.01 of the field). The picture is written to a PNG, read back and traced
(`mjthread.thread_from`), and each policy plays `evolve solve`'s episode from a random start of the
same seed, beside the iterated heuristic. Drawings the tracer refuses are counted, not scored.
The share of episodes within 0.35 (order-free) after 10 actions is the target figure.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from evolve import shelf
from evolve.solve import solve
from lab.cli import out_file, parser, run, seed_type
from mjthread import make_backend
from mjthread.cli import bounded_int
from mjthread.files import write_image, write_json
from mjthread.render import line_drawing
from mjthread.specs import make_thread
from mjthread.shapes import SHAPES, named_shape

HERE = Path(__file__).resolve().parent.parent / "results"
"""The results folder."""
TARGET = 0.35
"""The order-free score a drawn goal counts as reached at."""


def drawings(backend, count: int, seed: int) -> list[dict]:
    """`count` hand-drawn goals: each the picture (H, W, 3) uint8 and how it was drawn."""
    rng = np.random.default_rng([seed, 7])
    out = []
    for k in range(count):
        shape = SHAPES[k % len(SHAPES)] if k % 2 else None  # every other one a named shape, the rest random threads
        line = backend.draw(1, rng)[0] if shape is None else named_shape(shape, backend.n_nodes, backend.spacing,
                                                                          backend.angle_limit, rng=rng)
        centre = line.mean(axis=0)
        line = centre + (line - centre) * rng.uniform(0.9, 1.1)
        phase, wobble = rng.uniform(0, 2 * np.pi, 2), rng.uniform(0.005, 0.015)
        t = np.linspace(0, 1, len(line))[:, None]
        line = np.clip(line + wobble * np.sin(2 * np.pi * 3 * t + phase), -0.98, 0.98)
        size = int(round(np.exp(rng.uniform(np.log(64), np.log(4096)))))
        width = max(1.0, size * rng.uniform(0.004, 0.02))
        out.append({"picture": line_drawing(line, size, width), "shape": shape or "random", "size": size, "width": width})
    return out


def played(spec: str):
    """The shelf policy a `--policies` entry names: NAME, or NAME:MODEL for a traced policy checking on MODEL."""
    name, _, model = spec.partition(":")
    policy = shelf.load(name)
    if model and not policy.config.policy_config.checks:
        raise ValueError(f"--policies {spec}: {name} is not a traced policy; only a traced policy checks on a model")
    return policy.checked_on(model=model) if model else policy


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.drawn", __doc__.splitlines()[0])
    p.add_argument("--drawings", type=bounded_int(1, 4096), default=64, help="drawn goals (default 64)")
    p.add_argument("--policies", nargs="+", default=[f"closed-loop-traced-shift-k16-s{s}" for s in range(3)],
                   help="shelf policies, NAME or NAME:MODEL (a traced policy checking on MODEL, e.g. world); "
                        "default the traced policy with 16 checks, 3 seeds")
    p.add_argument("--backend", choices=("kinematic", "mujoco"), default="kinematic", help="the world (default kinematic)")
    p.add_argument("--actions", type=bounded_int(1, 100), default=10, help="actions per episode (default 10)")
    p.add_argument("--seed", type=seed_type, default=20261224, help="seed of the drawings and the starts (default 20261224)")
    p.add_argument("--out", type=out_file, help="JSON output (default results/drawn-goals[-on-mujoco].json)")
    p.add_argument("--example", type=out_file, help="only write the study's first drawing of an S to this PNG")
    args = p.parse_args(argv)
    if args.example is not None:
        write_image(args.example, next(d for d in drawings(make_backend("kinematic"), 6, args.seed) if d["shape"] == "s")["picture"])
        print(f"wrote {args.example}")
        return 0
    policies = {spec: played(spec) for spec in args.policies}
    out = args.out or HERE / f"drawn-goals{'-on-mujoco' if args.backend == 'mujoco' else ''}.json"
    backend = make_backend(args.backend)
    pictures = drawings(backend, args.drawings, args.seed)
    rows, refused = [], []
    with tempfile.TemporaryDirectory() as folder:
        for k, drawn in enumerate(pictures):
            path = Path(folder) / f"goal-{k}.png"
            write_image(path, drawn.pop("picture"))
            rng = np.random.default_rng([args.seed, k])
            try:
                goal = make_thread(str(path), backend, name="drawing")
            except ValueError as exc:
                refused.append({**drawn, "reason": str(exc).replace(str(path), f"goal-{k}.png")})
                continue
            start = make_thread("random", backend, rng=rng).state
            row = {**drawn, "fit_error": goal.line.fit_error, "length_ratio": goal.line.length_ratio, "policies": {}}
            for spec, policy in policies.items():
                began = time.perf_counter()
                solution = solve(policy, backend, start, goal.state, actions=args.actions, heuristic="heuristic" not in row)
                row.setdefault("heuristic", solution.heuristic)
                row["policies"][spec] = {"final": solution.final, "actions": len(solution.actions),
                                                "seconds": round(time.perf_counter() - began, 2)}
            rows.append(row)
            print(f"drawing {k} ({drawn['shape']}, {drawn['size']} px): " + ", ".join(
                f"{name} {e['final']:.3f}" for name, e in row["policies"].items()) + f"; heuristic {row['heuristic']:.3f}", flush=True)
    summary = {name: summarize([r["policies"][name]["final"] for r in rows]) for name in args.policies}
    summary["heuristic"] = summarize([r["heuristic"] for r in rows])
    write_json(out, {"command": "python -m lab.drawn " + " ".join(argv if argv is not None else sys.argv[1:]),
                     "backend": args.backend, "actions": args.actions, "seed": args.seed, "score": "order-free",
                     "target": TARGET, "drawings": args.drawings, "refused": refused, "summary": summary, "episodes": rows})
    for name, entry in summary.items():
        print(f"{name}: mean {entry['mean']:.3f}, median {entry['median']:.3f}, within {TARGET} {entry['reached']:.0%}")
    print(f"{len(refused)} of {args.drawings} drawings refused; wrote {out}")
    return 0


def summarize(finals: list[float]) -> dict:
    """Mean, median and the share within TARGET of final scores."""
    finals = np.asarray(finals)
    return {"mean": float(finals.mean()), "median": float(np.median(finals)), "reached": float((finals <= TARGET).mean()),
            "episodes": int(finals.size)}


if __name__ == "__main__":
    run(main, "python -m lab.drawn")
