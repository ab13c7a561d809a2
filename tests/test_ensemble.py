import json

import numpy as np
import pytest

from evolve import Architecture, Ensemble
from evolve.ensemble import population_kernels
from evolve.paint import PaintCache

SMALL = Architecture(((2, 3), (3, 2)), kernel_size=5)


def test_table_one_has_160_slots_in_four_layers():
    arch = Architecture()
    assert arch.slots == 160 and [s.stop - s.start for s in arch.layer_slots] == [16, 64, 64, 16]
    kernels = Ensemble.random(np.random.default_rng(0)).kernels()
    assert [k.shape for k in kernels] == [(8, 2, 17, 17), (8, 8, 17, 17), (8, 8, 17, 17), (2, 8, 17, 17)]
    assert all(np.abs(k).max() <= 1 for k in kernels)


@pytest.mark.parametrize("layers, match", [
    (((2, 8), (4, 2)), "layer 0 gives 8 maps but layer 1 takes 4"),
    (((2, 3),), "last layer"),
    (((2, 0), (0, 2)), "layers must be an integer in 1..1024"),
    (((2.5, 2),), "layers must be an integer"),
])
def test_layers_that_do_not_chain_are_rejected(layers, match):
    with pytest.raises(ValueError, match=match):
        Architecture(layers)


def test_even_kernel_size_is_rejected():
    with pytest.raises(ValueError, match="kernel_size"):
        Architecture(kernel_size=16)


def test_json_round_trip_is_exact():
    ensemble = Ensemble.random(np.random.default_rng(4), SMALL)
    back = Ensemble.from_json(ensemble.to_json())
    assert back == ensemble
    for a, b in zip(back.kernels(), ensemble.kernels()):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("edit, match", [
    (lambda d: "{not json", "does not parse"),
    (lambda d: json.dumps({**d, "format": "other"}), "format"),
    (lambda d: json.dumps({**d, "cppns": d["cppns"][:-1]}), "CPPNs"),
    (lambda d: json.dumps({**d, "architecture": {"layers": [[2, 5], [3, 2]], "kernel_size": 5}}), "layer 0"),
    (lambda d: json.dumps({**d, "cppns": [{"tree": 1}] + d["cppns"][1:]}), r"cppns\[0\]"),
])
def test_malformed_ensemble_json_names_the_problem(edit, match):
    data = json.loads(Ensemble.random(np.random.default_rng(0), SMALL).to_json())
    with pytest.raises(ValueError, match=match):
        Ensemble.from_json(edit(data))


def test_population_kernels_stack_the_individuals():
    rng = np.random.default_rng(1)
    population = [Ensemble.random(rng, SMALL) for _ in range(3)]
    cache = PaintCache()
    stacked = population_kernels(population, cache=cache)
    assert [k.shape for k in stacked] == [(3, 3, 2, 5, 5), (3, 2, 3, 5, 5)]
    for p, ensemble in enumerate(population):
        for layer, kernels in zip(stacked, ensemble.kernels()):
            assert np.array_equal(layer[p], kernels)
    population_kernels(population, cache=cache)
    assert cache.reused == 3 * SMALL.slots


def test_kernels_scale_with_the_resolution():
    arch = Architecture()
    assert arch.kernel_size_at(48) == 17 and arch.kernel_size_at(96) == 33 and arch.kernel_size_at(24) == 9
    kernels = Ensemble.random(np.random.default_rng(0), arch).kernels(33)
    assert kernels[1].shape == (8, 8, 33, 33)
