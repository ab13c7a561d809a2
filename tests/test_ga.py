import dataclasses

import numpy as np
import pytest

from evolve import Architecture, Ensemble
from evolve.ga import GAConfig, elite_indices, next_generation, rank

ARCH = Architecture(((2, 2), (2, 2)), kernel_size=3)


def population(rng, size):
    return [Ensemble.random(rng, ARCH) for _ in range(size)]


def test_rank_puts_the_lowest_score_first_and_nan_last():
    assert list(rank(np.array([0.5, np.nan, 0.1, 0.5]))) == [2, 0, 3, 1]


def test_elite_is_kept_unchanged_and_best_first():
    rng = np.random.default_rng(0)
    config = GAConfig(population=8, elite=0.25)
    pop = population(rng, 8)
    fitness = np.array([0.9, 0.2, 0.5, 0.1, 0.7, 0.3, 0.8, 0.6])
    new, _ = next_generation(pop, fitness, rng, config)
    assert len(new) == 8 and new[0] is pop[3] and new[1] is pop[1]


def test_distinct_elite_passes_clones_over_unless_too_few_are_distinct():
    rng = np.random.default_rng(4)
    a, b, c = population(rng, 3)
    pop = [a, a, b, a, c, b, a, a]  # clones score alike: the first a is best
    fitness = np.array([0.1, 0.1, 0.3, 0.1, 0.5, 0.3, 0.1, 0.1])
    plain = GAConfig(population=8, elite=0.5)
    assert [pop[i] for i in elite_indices(pop, fitness, plain)] == [a, a, a, a]
    distinct = dataclasses.replace(plain, distinct_elite=True)
    assert list(elite_indices(pop, fitness, distinct)) == [0, 2, 4, 1]  # a, b, c, then the best clone
    new, _ = next_generation(pop, fitness, rng, distinct)
    assert new[:3] == [a, b, c]


def test_children_only_come_from_the_elite():
    rng = np.random.default_rng(1)
    config = GAConfig(population=8, elite=0.25, mutation_rate=0.0)
    pop = population(rng, 8)
    fitness = rng.random(8)
    new, record = next_generation(pop, fitness, rng, config)
    elite = new[:2]
    for child, (a, b) in zip(new[2:], record.parents):
        assert a != b
        for s, cppn in enumerate(child.cppns):
            assert cppn in (elite[a].cppns[s], elite[b].cppns[s])


def test_mutation_rates_and_shares_hold_statistically():
    rng = np.random.default_rng(2)
    config = GAConfig(population=64)
    pop = [Ensemble.random(rng) for _ in range(8)] * 8
    modified = replaced = copied = slots = 0
    for _ in range(3):
        _, record = next_generation(pop, rng.random(64), rng, config)
        modified += record.modified
        replaced += record.replaced
        copied += record.copied
        slots += record.slots
    mutations = modified + replaced + copied
    assert slots == 3 * 56 * 160
    assert abs(mutations / slots - 0.05) < 0.006  # ~1350 mutations: 5 sigma is about 0.003
    assert abs(modified / mutations - 0.5) < 0.05
    assert abs(replaced / mutations - 0.25) < 0.05 and abs(copied / mutations - 0.25) < 0.05


def test_crossover_takes_each_parent_half_the_time():
    rng = np.random.default_rng(3)
    config = GAConfig(population=16, elite=0.125, mutation_rate=0.0)
    pop = [Ensemble.random(rng) for _ in range(16)]
    new, record = next_generation(pop, np.arange(16.0), rng, config)
    from_first = [np.mean([c is new[a].cppns[s] for s, c in enumerate(child.cppns)]) for child, (a, b) in zip(new[2:], record.parents)]
    assert abs(np.mean(from_first) - 0.5) < 0.05


def test_same_seed_same_generation():
    pop = population(np.random.default_rng(4), 8)
    fitness = np.random.default_rng(5).random(8)
    config = GAConfig(population=8)
    a, _ = next_generation(pop, fitness, np.random.default_rng(6), config)
    b, _ = next_generation(pop, fitness, np.random.default_rng(6), config)
    assert a == b


@pytest.mark.parametrize("kwargs, match", [
    ({"population": 1}, "population"), ({"population": -4}, "population"), ({"mutation_rate": 1.5}, "mutation_rate"),
    ({"modify_share": 0.8, "replace_share": 0.5}, "exceed"), ({"population": 4, "elite": 0.0}, "elite"),
    ({"population": 8, "islands": 3}, "islands"), ({"population": 8, "islands": 8}, "islands"), ({"islands": 0}, "islands"),
])
def test_bad_ga_config(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GAConfig(**kwargs)


def test_population_size_must_match():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="individuals"):
        next_generation(population(rng, 3), np.zeros(3), rng, GAConfig(population=4))


def island_of(new, old, size):
    """The island (block of `size` in `old`) of each CPPN of each individual of `new`."""
    home = {id(c): i // size for i, e in enumerate(old) for c in e.cppns}
    return [{home[id(c)] for c in e.cppns} for e in new]


def test_islands_breed_apart_and_the_best_island_comes_first():
    rng = np.random.default_rng(7)
    config = GAConfig(population=12, elite=0.5, mutation_rate=0.0, islands=3)
    pop = population(rng, 12)
    fitness = rng.random(12)
    new, record = next_generation(pop, fitness, rng, config)
    assert new[0] is pop[int(np.argmin(fitness))] and record.parents.shape == (6, 2)
    homes = island_of(new, pop, 4)
    for block in range(3):  # every member of a block descends from one island only, its elite first
        origins = set().union(*homes[block * 4:(block + 1) * 4])
        assert len(origins) == 1
        island = origins.pop()
        scores = fitness[island * 4:(island + 1) * 4]
        assert [new[block * 4 + k] for k in range(2)] == [pop[island * 4 + j] for j in np.argsort(scores)[:2]]
    order = [homes[block * 4].copy().pop() for block in range(3)]
    assert order in ([0, 1, 2], [1, 2, 0], [2, 0, 1])  # rotated, the ring kept


def test_migration_sends_each_islands_best_to_the_next_one_in_the_ring():
    rng = np.random.default_rng(8)
    config = GAConfig(population=12, elite=0.5, islands=3)
    pop, fitness = population(rng, 12), rng.random(12)
    stay, _ = next_generation(pop, fitness, np.random.default_rng(9), config)
    moved, _ = next_generation(pop, fitness, np.random.default_rng(9), config, migrate=True)
    for block in range(3):
        assert moved[((block + 1) % 3) * 4 + 3] is moved[block * 4]  # the last place of the next block
        assert moved[block * 4:block * 4 + 3] == stay[block * 4:block * 4 + 3]
    single = GAConfig(population=12, elite=0.25)
    assert next_generation(pop, fitness, np.random.default_rng(9), single, migrate=True)[0] == \
        next_generation(pop, fitness, np.random.default_rng(9), single)[0]  # one island: nothing to migrate
