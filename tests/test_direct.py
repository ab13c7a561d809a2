import numpy as np

from lab.cli import status
from lab.direct import evolve_direct, main, next_generation, random_population
from evolve.ga import GAConfig
from evolve.run import Run
from conftest import tiny


def test_a_direct_generation_keeps_the_size_the_elite_and_the_weight_range():
    rng = np.random.default_rng(0)
    population = random_population(rng, 16, 6, 5)
    fitness = rng.random(16)
    config = GAConfig(population=16, mutation_rate=0.5)
    children, counts = next_generation(population, fitness, rng, config, sigma=0.3)
    assert children.shape == population.shape and children.dtype == np.float32
    elite = np.argsort(fitness, kind="stable")[: config.elite_count]
    assert np.array_equal(children[: config.elite_count], population[elite])
    assert np.abs(children).max() <= 1 and counts["modified"] + counts["replaced"] + counts["copied"] > 0


def test_without_mutation_every_child_kernel_is_an_elite_parents_kernel_in_that_slot():
    rng = np.random.default_rng(1)
    population = random_population(rng, 16, 6, 3)
    fitness = rng.random(16)
    children, counts = next_generation(population, fitness, rng, GAConfig(population=16, mutation_rate=0.0), sigma=0.3)
    elite = population[np.argsort(fitness, kind="stable")[:2]]
    assert counts == {"modified": 0, "replaced": 0, "copied": 0}
    for child in children[2:]:
        assert all(any(np.array_equal(child[s], parent[s]) for parent in elite) for s in range(6))


def test_direct_run_is_seeded_and_sees_the_tasks_of_evolve_train(tmp_path):
    config = tiny(generations=2)
    a, b = evolve_direct(config, out=None), evolve_direct(config, out=None)
    assert a["curve"] == b["curve"] and a["scores"] == b["scores"] and len(a["curve"]["best"]) == 2
    assert a["weights"] == sum(i * o for i, o in config.layers) * 25 and len(a["scores"]["policy"]) == 8
    run = Run.create(tmp_path / "cppn", config)
    final = run.train(out=None)  # the same final tasks: the baselines score the same
    assert final["scores"]["heuristic"] == a["scores"]["heuristic"] and final["scores"]["random"] == a["scores"]["random"]
    out = tmp_path / "d.json"
    bad = lambda argv: status(lambda: main(argv), "python -m lab.direct")
    assert bad(["--preset", "paper-one-step", "--generations", "0", "--out", str(out), "--quiet"]) == 2
    assert bad(["--sigma", "-1", "--out", str(out)]) == 2 and not out.exists()
