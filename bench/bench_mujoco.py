"""MuJoCo backend throughput against a bare `Batch.rollout` of the same work, render rate, and agreement figures.

    .venv/bin/python bench/bench_mujoco.py [--batches 256 1024] [--threads 1 2] [--repeat 2] [--seed 0]

For each batch size and thread count: manipulations per second of `MujocoBackend.apply`
(random nodes, targets uniform in the field, from settled random states), beside one bare
`mujoco.batch.Batch.rollout` call on the same model, from the same states, stepping each
simulation the mean number of steps our calls took (the same total step count) with the
same gripper controls: our overhead ratio is ours / bare. Then the placement error, the
distance between the kinematic and the physics result of the same manipulations, the
camera mask's agreement with the direct raster (IoU), and observation rates. Plain
prints, nothing asserted.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported

import mujoco  # noqa: E402
import mujoco.batch  # noqa: E402
import numpy as np  # noqa: E402

from mjthread import distance, make_backend, rasterize  # noqa: E402
from mjthread.geometry import point_to_cell, segment_lengths  # noqa: E402
from mjthread.shapes import random_walks  # noqa: E402
from mjthread.backends.mujoco_camera import rendering_problem  # noqa: E402
from mjthread.backends.mujoco_program import CONTROL_SPEC  # noqa: E402


def bare_rollout(backend, states, node, target, steps: int, threads: int) -> float:
    """Seconds for one Batch.rollout of `steps` steps per simulation, loaded as `apply` loads them."""
    scene = backend.scene
    program = backend._program(states, node, target)
    control = program.control(scene, np.arange(len(states)), 0, steps)
    batch = mujoco.batch.Batch(scene.model, len(states), threads)
    batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    batch.bind("qpos")[:, scene.vertex_qpos] = scene.qpos(backend._lift(states))
    batch.expand("eq_obj2id")[:, scene.weld] = scene.vertex_body[node]
    start = time.perf_counter()
    batch.rollout(steps, control=control, control_spec=CONTROL_SPEC, record=())
    return time.perf_counter() - start


def centreline_cells(states: np.ndarray, samples: int = 64) -> np.ndarray:
    """Cells the polylines of states (B, n, 2) pass through: (B, 48, 48) uint8 (an ideal thin-thread camera)."""
    t = np.linspace(0.0, 1.0, samples, endpoint=False)[None, None, :, None]
    points = states[:, :-1, None] + t * np.diff(states, axis=1)[:, :, None]
    points = np.concatenate([points.reshape(len(states), -1, 2), states[:, -1:]], axis=1)
    row, col = point_to_cell(points)
    out = np.zeros((len(states), 48 * 48), dtype=np.uint8)
    out[np.arange(len(states))[:, None], row * 48 + col] = 1
    return out.reshape(-1, 48, 48)


def iou(a, b):
    a, b = a.astype(bool), b.astype(bool)
    return (a & b).sum(axis=(-2, -1)) / (a | b).sum(axis=(-2, -1))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batches", type=int, nargs="+", default=[256, 1024])
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--frames", type=int, default=256, help="observations timed per camera view")
    p.add_argument("--repeat", type=int, default=2, help="timings per figure; the fastest counts (the machine may be shared)")
    args = p.parse_args()

    backend = make_backend("mujoco", observation="raster")
    cfg = backend.config
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; mujoco {mujoco.__version__}")
    print(f"thread: {cfg.n_nodes} vertices, spacing {cfg.spacing:.4f}, young {cfg.young:g}, timestep {cfg.timestep}, "
          f"speed {cfg.speed}, lift {cfg.lift}, glide {cfg.glide}, hold {cfg.hold} s")
    rng = np.random.default_rng(args.seed)
    biggest = max(args.batches)
    start = time.perf_counter()
    states = backend.random_states(biggest, rng)
    settling = time.perf_counter() - start
    walks = random_walks(biggest, cfg.n_nodes, cfg.spacing, np.radians(cfg.shape_angle), np.random.default_rng(args.seed))
    print(f"random_states({biggest}): {settling:.1f} s (walks laid down and settled; they moved by D mean "
          f"{distance(states, walks).mean():.1e}, max {distance(states, walks).max():.1e})")
    node = rng.integers(0, cfg.n_nodes, biggest)
    target = rng.uniform(-1.0, 1.0, (biggest, 2))

    print(f"\nmanipulations/s (best of {args.repeat}, ours and bare interleaved)"
          "\n                            ours      bare rollout   ours/bare   steps/manipulation")
    results = {}
    for batch in args.batches:
        for threads in args.threads:
            ours = make_backend("mujoco", observation="raster", threads=threads)
            s, g, t = states[:batch], node[:batch], target[:batch]
            best, best_bare = np.inf, np.inf
            for _ in range(args.repeat):
                begin = time.perf_counter()
                result = ours.apply(s, g, t)
                best = min(best, time.perf_counter() - begin)
                steps = ours.last_steps.sum()
                best_bare = min(best_bare, bare_rollout(ours, s, g, t, int(np.ceil(steps / batch)), threads))
            results[batch] = (result, ours.last_failed.copy(), ours.last_off_table.copy())
            print(f"  batch {batch:5d}, {threads} thread{'s' if threads > 1 else ' '}  {batch / best:8.1f}  {batch / best_bare:12.1f}"
                  f"   {best_bare / best:9.3f}   {steps / batch:8.0f}   (failed {ours.last_failed.sum()}, "
                  f"not at rest {(~ours.last_at_rest).sum()})")

    result, failed, off_table = results[biggest]
    ok = ~failed
    error = np.sqrt(((result[np.arange(biggest), node] - target) ** 2).sum(axis=1))[ok]
    inside = (np.abs(target) <= 1.0 - 2 * cfg.radius).all(axis=1)[ok]
    stretch = np.abs(segment_lengths(result[ok]) / cfg.spacing - 1.0).max()
    print(f"\nedges after manipulation: largest deviation from the spacing {100 * stretch:.3f}%")
    print(f"placement error (batch {biggest}): mean {error.mean():.4f}, p99 {np.percentile(error, 99):.4f}, max {error.max():.4f};"
          f" max for targets 0.02 or more inside the rim {error[inside].max():.4f}; above 0.03: {(error > 0.03).sum()}")
    print(f"threads left with a vertex off the table: {off_table.sum()} of {biggest}")
    kinematic = make_backend("kinematic").apply(states, node, target)
    between = distance(kinematic, result)[ok]
    moved = distance(states, result)[ok]
    print(f"kinematic vs physics, same start, node and target: mean D {between.mean():.4f} (median {np.median(between):.4f}); "
          f"mean D(start, physics result) {moved.mean():.4f}; ratio {between.mean() / moved.mean():.2f}")

    problem = rendering_problem()
    frames = states[: args.frames]
    start = time.perf_counter()
    raster = rasterize(frames)
    raster_rate = len(frames) / (time.perf_counter() - start)
    print(f"\nobservations 48x48: direct raster {raster_rate:,.0f} /s")
    ideal = iou(centreline_cells(frames), raster)
    print(f"  cells an exact thin centreline crosses vs the node raster: IoU mean {ideal.mean():.3f}, min {ideal.min():.3f}")
    if problem:
        print(f"  camera: skipped ({problem})")
        return
    for view in ("beads", "thread"):
        camera = make_backend("mujoco", camera=view)
        camera.observe(frames[:1])  # make the EGL context
        start = time.perf_counter()
        masks = camera.observe(frames)
        rate = len(frames) / (time.perf_counter() - start)
        agree = iou(masks, raster)
        print(f"  camera ({view}, rendered {48 * cfg.render_scale}px, any-pooled): {rate:6.1f} /s;"
              f" IoU with the raster mean {agree.mean():.3f}, min {agree.min():.3f}; raster cells seen {(raster <= masks).all()}")
        camera.close()


if __name__ == "__main__":
    main()
