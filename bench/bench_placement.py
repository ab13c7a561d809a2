"""How often the physics thread misbehaves: rare outcomes of many random manipulations.

    .venv/bin/python bench/bench_placement.py [--count 6000] [--nodes 10] [--seed 0] [--set friction=1 lift=0.1]

Applies `count` random manipulations (random node, target uniform in the field, from
settled random states) on the MuJoCo backend with its default options, or with the
options given by --set, and counts the outcomes the tests assert never happen: a grasped
node more than 0.03 from its target, an edge more than 5% off the spacing, a vertex left
off the table (`last_off_table`), a thread not at rest at the settle cap, a divergence.
Short threads (the tests use 8-12 vertices) swing more and show these most. Set
MJTHREAD_SCENE to compare another scene file. Plain prints, nothing asserted.
"""

from __future__ import annotations

import argparse
import ast
import time

import numpy as np

from mjthread import make_backend
from mjthread.geometry import segment_lengths


def option(text: str) -> tuple[str, object]:
    """'name=value' -> (name, value), the value read as a Python literal."""
    name, _, value = text.partition("=")
    try:
        return name, ast.literal_eval(value)
    except (ValueError, SyntaxError):
        raise argparse.ArgumentTypeError(f"--set expects name=value with a number or string value, got {text!r}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--count", type=int, default=6000)
    p.add_argument("--nodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", type=option, nargs="*", default=[], metavar="NAME=VALUE", help="MujocoConfig options")
    args = p.parse_args()

    options = dict(args.set)
    try:
        backend = make_backend("mujoco", n_nodes=args.nodes, observation="raster", **options)
    except (TypeError, ValueError) as error:
        p.error(f"--set: {error}")
    rng = np.random.default_rng(args.seed)
    states = backend.random_states(args.count, rng)
    node = rng.integers(0, args.nodes, args.count)
    target = rng.uniform(-1.0, 1.0, (args.count, 2))
    start = time.perf_counter()
    result = backend.apply(states, node, target)
    seconds = time.perf_counter() - start

    ok = ~backend.last_failed
    error = np.sqrt(((result[np.arange(args.count), node] - target) ** 2).sum(axis=1))
    stretched = (np.abs(segment_lengths(result) / backend.spacing - 1.0) > 0.05).any(axis=1)
    print(f"{args.count} manipulations of {args.nodes} vertices, options {options or 'default'}: "
          f"{args.count / seconds:.1f} /s, {backend.last_steps.mean():.0f} steps each")
    print(f"  placement error mean {error[ok].mean():.4f}, p99 {np.percentile(error[ok], 99):.4f}, max {error[ok].max():.4f}")
    counts = {
        "placement error above 0.03": int((ok & (error > 0.03)).sum()),
        "an edge more than 5% off the spacing": int((ok & stretched).sum()),
        "a vertex off the table": int(backend.last_off_table.sum()),
        "not at rest at the settle cap": int((~backend.last_at_rest).sum()),
        "diverged": int(backend.last_failed.sum()),
    }
    for what, count in counts.items():
        print(f"  {what:38s} {count:6d}  ({100 * count / args.count:.2f}%)")


if __name__ == "__main__":
    main()
