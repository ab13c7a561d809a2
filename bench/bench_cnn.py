"""CNN forwards per second at P individuals x T tasks, against per-individual conv2d.

    .venv/bin/python bench/bench_cnn.py [--population 64] [--tasks 64] [--baseline-individuals 8] [--device cuda]

Prints: our batched FFT CNN beside a plain loop of
`torch.nn.functional.conv2d` per individual (the faster of the default and channels-last
layouts, measured on a subset of individuals in the same run); single-policy inference
(P = 1 at 64, 128 and 512 tasks) against the population's per-forward rate, on a quiet
machine and beside a process that keeps one core busy; the same for a population bred by
the GA (its first layer computed once per distinct kernel row); where the time goes per layer; and
painting time per generation with and without the genome cache. With `--device cuda`: the
CNN part of a paper generation (painting by the torch painter, and the forwards) on the GPU,
against conv2d per individual on the GPU.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time

import numpy as np
import torch
import torch.nn.functional as F

from evolve import Ensemble, cnn_forward
from evolve.ensemble import population_kernels
from evolve.paint import PaintCache, paint
from evolve.ga import GAConfig, next_generation
from evolve.policy import fft_product, fft_size, _softmax_maps
from mjthread import make_backend, make_tasks, rasterize


def best_of(repeats, fn):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def conv2d_loop(kernels, obs, individuals, channels_last):
    x0 = torch.as_tensor(obs, dtype=torch.float32)
    device = x0.device
    fmt = torch.channels_last if channels_last else torch.contiguous_format
    with torch.no_grad():
        for p in range(individuals):
            h = x0.contiguous(memory_format=fmt)
            for w in kernels:
                weight = torch.as_tensor(w[p], device=device).contiguous(memory_format=fmt)
                h = _softmax_maps(F.conv2d(h, weight, padding=weight.shape[-1] // 2)).contiguous(memory_format=fmt)


def layer_breakdown(kernels, obs):
    """Seconds per layer and stage of one FFT forward of the whole population."""
    weights = [torch.as_tensor(w) for w in kernels]
    x = torch.as_tensor(obs, dtype=torch.float32)
    R, k = x.shape[-1], weights[0].shape[-1]
    n = fft_size(R, k)
    rows = []
    with torch.no_grad():
        xf = torch.fft.rfft2(x, s=(n, n))
        h = None
        for layer, w in enumerate(weights):
            t0 = time.perf_counter()
            wf = torch.fft.rfft2(torch.flip(w, dims=(-2, -1)), s=(n, n))
            t1 = time.perf_counter()
            parts = []
            t_in = t_conv = t_soft = 0.0
            for start in range(w.shape[0]):  # one individual at a time, as cnn_forward chunks T = 64 tasks
                a = time.perf_counter()
                hf = xf if layer == 0 else torch.fft.rfft2(h[start:start + 1], s=(n, n))
                b = time.perf_counter()
                y = fft_product(hf, wf[start:start + 1], R, k)
                c = time.perf_counter()
                parts.append(_softmax_maps(y))
                t_in, t_conv, t_soft = t_in + b - a, t_conv + c - b, t_soft + time.perf_counter() - c
            h = torch.cat(parts)
            rows.append((layer, tuple(w.shape[1:3]), t1 - t0, t_in, t_conv, t_soft))
    return rows


def _spin(stop) -> None:
    while not stop.is_set():
        sum(range(10_000))


def single_policy(kernels, obs) -> list[tuple[int, float]]:
    """Forwards per second of one policy at 64, 128 and 512 tasks."""
    one = [k[:1] for k in kernels]
    return [(T, T / best_of(3, lambda T=T: cnn_forward(one, obs[:T]))) for T in (64, 128, 512)]


def _busy_call(fn):
    """fn() while another process keeps one core busy."""
    stop = multiprocessing.Event()
    spinner = multiprocessing.Process(target=_spin, args=(stop,), daemon=True)
    spinner.start()
    try:
        return fn()
    finally:
        stop.set()
        spinner.join()


def painting(rng, generations=3):
    """Seconds to paint each generation's population with and without the genome cache."""
    population = [Ensemble.random(rng) for _ in range(64)]
    cache = PaintCache()
    population_kernels(population, cache=cache)
    with_cache, without, painted = [], [], []
    for _ in range(generations):
        population, _ = next_generation(population, rng.random(64), rng, GAConfig())
        before = cache.painted
        with_cache.append(best_of(1, lambda: population_kernels(population, cache=cache)))
        painted.append(cache.painted - before)
        without.append(best_of(1, lambda: paint([c for e in population for c in e.cppns], 17)))
    return np.mean(with_cache), np.mean(without), np.mean(painted)


def on_cuda(population, obs, tasks_per_generation: int) -> None:
    """The CNN part of a paper generation on the GPU: painting and forwards, against per-individual conv2d there."""
    device = torch.device("cuda")
    print(f"device: {torch.cuda.get_device_name(device)}")

    def synced(fn):
        def call():
            fn()
            torch.cuda.synchronize()
        return call

    kernels = population_kernels(population, device="cuda")
    x = torch.as_tensor(obs, dtype=torch.float32, device=device)
    cnn_forward(kernels, x, device=device)  # warm-up (cuFFT plans)
    paint_s = best_of(5, synced(lambda: population_kernels(population, device="cuda")))
    ours = best_of(5, synced(lambda: cnn_forward(kernels, x, device=device)))
    base = best_of(2, synced(lambda: conv2d_loop(kernels, x, len(population), False)))
    P, T = len(population), obs.shape[0]
    print(f"  painting 64 x 160 CPPNs (torch painter)   {paint_s * 1e3:8.1f} ms")
    print(f"  batched FFT (cnn_forward)                 {ours * 1e3:8.1f} ms  {P * T / ours:9.0f} forwards/s   ratio {base / ours:5.1f}x")
    print(f"  conv2d per individual                     {base * 1e3:8.1f} ms  {P * T / base:9.0f} forwards/s")
    print(f"  CNN part of a paper generation ({tasks_per_generation} one-step tasks): {(paint_s + ours) * 1e3:.1f} ms")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--population", type=int, default=64)
    p.add_argument("--tasks", type=int, default=64)
    p.add_argument("--baseline-individuals", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", default="cpu", choices=("cpu", "cuda"))
    args = p.parse_args()
    P, T = args.population, args.tasks
    rng = np.random.default_rng(args.seed)
    print(f"machine: {os.cpu_count()} cores, torch {torch.__version__}, {torch.get_num_threads()} threads")

    population = [Ensemble.random(rng) for _ in range(P)]
    kernels = population_kernels(population)
    backend = make_backend("kinematic")
    tasks = make_tasks(backend, max(T, 512), moves=1, rng=rng)
    obs = np.stack([rasterize(tasks.start), rasterize(tasks.goal)], axis=1)
    single_obs, obs = obs, obs[:T]
    print(f"input density {obs.mean():.3f}; P={P} individuals x T={T} tasks = {P * T} forwards")
    if args.device == "cuda":
        on_cuda(population, obs, T)
        return

    cnn_forward([k[:2] for k in kernels], obs[:2])  # warm-up
    ours = best_of(5, lambda: cnn_forward(kernels, obs))
    j = args.baseline_individuals
    base = {cl: best_of(2, lambda cl=cl: conv2d_loop(kernels, obs, j, cl)) * P / j for cl in (False, True)}
    baseline = min(base.values())
    print(f"\nCNN forwards, P={P} x T={T}:")
    print(f"  batched FFT (cnn_forward)   {P * T / ours:8.0f} /s  ({ours:.2f} s)   ratio {baseline / ours:5.1f}x")
    print(f"  conv2d per individual       {P * T / baseline:8.0f} /s  ({baseline:.2f} s; default layout "
          f"{base[False]:.1f} s, channels-last {base[True]:.1f} s; {j} individuals timed)")

    bred = population
    for _ in range(40):  # a population as the GA leaves it: the elite's genomes spread over many slots
        bred, _ = next_generation(bred, rng.random(P), rng, GAConfig(population=P))
    bred_kernels = population_kernels(bred)
    distinct = len({k.tobytes() for k in bred_kernels[0].reshape(P * 8, -1)})
    bred_s = best_of(5, lambda: cnn_forward(bred_kernels, obs))
    bred_base = best_of(2, lambda: conv2d_loop(bred_kernels, obs, j, base[True] < base[False])) * P / j
    print(f"  bred population (40 generations of random selection; {distinct} distinct of {P * 8} first-layer rows):")
    print(f"  batched FFT (cnn_forward)   {P * T / bred_s:8.0f} /s  ({bred_s:.2f} s)   ratio {bred_base / bred_s:5.1f}x "
          f"(conv2d {P * T / bred_base:.0f} /s)")

    rate = P * T / ours
    for busy in (False, True):
        print(f"\none policy (P=1), {'beside a process that keeps one core busy' if busy else 'quiet'}:")
        run = _busy_call if busy else (lambda fn: fn())
        population_rate = rate if not busy else P * T / run(lambda: best_of(1, lambda: cnn_forward(kernels, obs)))
        print(f"  population P={P} x T={T}: {population_rate:8.0f} forwards/s")
        for tasks_count, single in run(lambda: single_policy(kernels, single_obs)):
            print(f"  P=1 x T={tasks_count:<4d}             {single:8.0f} forwards/s   ratio {single / population_rate:.2f}")

    print("\nwhere the time goes (one forward, seconds):")
    print("  layer  maps    kernel FFT  input FFT  product+inverse  softmax")
    for layer, maps, t_w, t_in, t_conv, t_soft in layer_breakdown(kernels, obs):
        print(f"  {layer}      {maps[1]}->{maps[0]:<4d}  {t_w:8.2f}  {t_in:9.2f}  {t_conv:15.2f}  {t_soft:7.2f}")

    cached, uncached, painted = painting(rng)
    print(f"\npainting per generation (64 x 160 CPPNs, 17x17): with cache {cached * 1e3:.0f} ms "
          f"({painted:.0f} genomes painted), without {uncached * 1e3:.0f} ms, ratio {uncached / cached:.0f}x")


if __name__ == "__main__":
    main()
