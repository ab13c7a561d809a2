"""The genetic algorithm over CPPN ensembles (it knows nothing about threads).

One generation: sort the population by fitness (lower is better), keep the elite (the top
1/8 by default) unchanged, and fill the rest with children. A child takes each CPPN slot
from one of two distinct random elite parents with probability 1/2 each (crossover), then
each of its CPPNs mutates with probability 0.05: half of the mutations modify the CPPN
(`evolve.cppn.modify`), a quarter replace it by a new random CPPN, a quarter copy the CPPN
of another slot of the same child.

With `islands` > 1 the population is that many sub-populations of equal size (contiguous
blocks), each bred from its own elite only; on a migration generation each island's best
replaces the last child of the next island in a ring. The blocks are then rotated (which
keeps the ring) so that the island holding the generation's best comes first: index 0 is
always the best, as without islands.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from evolve.cppn import CPPNConfig, modify, random_cppn
from evolve.ensemble import Ensemble
from mjthread import validate


@dataclasses.dataclass(frozen=True)
class GAConfig:
    """Sizes and rates of the GA; the defaults are the paper's."""

    population: int = 64
    """Individuals per generation."""
    elite: float = 1 / 8
    """Fraction of the population kept and used as parents."""
    mutation_rate: float = 0.05
    """Probability that a child's CPPN mutates."""
    modify_share: float = 0.5
    """Share of mutations that modify the CPPN."""
    replace_share: float = 0.25
    """Share of mutations that replace it by a new random CPPN (the rest copy another slot)."""
    distinct_elite: bool = False
    """Keep only distinct ensembles in the elite: a clone of a kept one yields its place to the next best (off: the paper's)."""
    islands: int = 1
    """Sub-populations of population / islands individuals, each bred from its own elite (1: one population, the paper's)."""

    def __post_init__(self):
        validate.integer(self.population, "population", 2, 10**7)
        for name in ("elite", "mutation_rate", "modify_share", "replace_share"):
            validate.number(getattr(self, name), name, 0.0, 1.0)
        if self.modify_share + self.replace_share > 1.0 + 1e-12:
            raise ValueError("modify_share + replace_share must not exceed 1")
        validate.boolean(self.distinct_elite, "distinct_elite")
        if self.elite <= 0.0:
            raise ValueError(f"elite must be > 0 (at least one individual is kept), got {self.elite}")
        validate.integer(self.islands, "islands", 1, 10**7)
        if self.population % self.islands or self.population // self.islands < 2:
            raise ValueError(f"islands must divide the population into islands of at least 2, "
                             f"got {self.islands} islands of a population of {self.population}")

    @property
    def island_size(self) -> int:
        """Individuals per island."""
        return self.population // self.islands

    @property
    def elite_count(self) -> int:
        """Number of individuals kept per island: round(island_size * elite), at least 1."""
        return max(1, int(round(self.island_size * self.elite)))


@dataclasses.dataclass
class Breeding:
    """What one generation's breeding did (for the log)."""

    parents: np.ndarray
    """Parent indices (in the sorted elite) of each child, (children, 2)."""
    modified: int = 0
    """CPPNs modified."""
    replaced: int = 0
    """CPPNs replaced by random ones."""
    copied: int = 0
    """CPPNs copied from another slot."""
    slots: int = 0
    """CPPN slots of all children together."""


def rank(fitness: np.ndarray) -> np.ndarray:
    """Indices that sort `fitness` ascending (best first); ties keep population order."""
    fitness = np.asarray(fitness, dtype=np.float64)
    return np.argsort(np.where(np.isnan(fitness), np.inf, fitness), kind="stable")


def next_generation(population: Sequence[Ensemble], fitness: np.ndarray, rng: np.random.Generator,
                    config: GAConfig = GAConfig(), cppn_config: CPPNConfig = CPPNConfig(), *,
                    migrate: bool = False) -> tuple[list[Ensemble], Breeding]:
    """The next population: per island the elite (best first), then the children; the best
    island first. `migrate`: each island's best replaces the next island's last child. Also
    returns the `Breeding` record (parents index the island's elite)."""
    if len(population) != config.population or np.shape(fitness) != (config.population,):
        raise ValueError(f"need {config.population} individuals and fitness values, got {len(population)} and {np.shape(fitness)}")
    size, fitness = config.island_size, np.asarray(fitness, dtype=np.float64)
    children = size - config.elite_count
    record = Breeding(parents=np.zeros((config.islands * children, 2), dtype=np.int64))
    blocks, heads = [], []
    for i in range(config.islands):
        members, scores = population[i * size:(i + 1) * size], fitness[i * size:(i + 1) * size]
        kept = elite_indices(members, scores, config)
        elite, offspring = [members[k] for k in kept], []
        for c in range(i * children, (i + 1) * children):
            a, b = two_parents(rng, len(elite))
            record.parents[c] = (a, b)
            offspring.append(_child(elite[a], elite[b], rng, config, cppn_config, record))
        blocks.append(elite + offspring)
        heads.append(scores[kept[0]])
    if migrate and config.islands > 1:
        for i in range(config.islands):
            blocks[(i + 1) % config.islands][-1] = blocks[i][0]
    first = int(rank(np.array(heads))[0])
    return [e for block in blocks[first:] + blocks[:first] for e in block], record


def elite_indices(population: Sequence[Ensemble], fitness: np.ndarray, config: GAConfig) -> np.ndarray:
    """Indices of the elite of one island (or of the whole population), best first, (elite_count,).
    With `distinct_elite`, clones of a better individual come last, kept only where there are
    fewer distinct ensembles than elite places."""
    order = rank(fitness)
    if config.distinct_elite:
        seen, firsts, clones = set(), [], []
        for i in order:
            (clones if population[i] in seen else firsts).append(i)
            seen.add(population[i])
        order = np.array(firsts + clones, dtype=np.int64)
    return order[: config.elite_count]


def two_parents(rng: np.random.Generator, count: int) -> tuple[int, int]:
    """Two distinct elite indices in [0, count), drawn uniformly (0, 0 when the elite is one)."""
    if count == 1:
        return 0, 0
    a, b = rng.choice(count, size=2, replace=False)
    return int(a), int(b)


def _child(a: Ensemble, b: Ensemble, rng, config: GAConfig, cppn_config: CPPNConfig, record: Breeding) -> Ensemble:
    slots = len(a.cppns)
    from_b = rng.random(slots) < 0.5
    cppns = [b.cppns[s] if from_b[s] else a.cppns[s] for s in range(slots)]
    mutate = rng.random(slots) < config.mutation_rate
    kind = rng.random(slots)
    for s in np.flatnonzero(mutate):
        if kind[s] < config.modify_share:
            cppns[s] = modify(cppns[s], rng, cppn_config)
            record.modified += 1
        elif kind[s] < config.modify_share + config.replace_share:
            cppns[s] = random_cppn(rng, cppn_config)
            record.replaced += 1
        elif slots > 1:
            source = (s + 1 + int(rng.integers(slots - 1))) % slots
            cppns[s] = cppns[source]
            record.copied += 1
    record.slots += slots
    return Ensemble(tuple(cppns), a.architecture)
