import json

import numpy as np
import torch
import torch.nn.functional as F

from evolve.policy import PolicyConfig
from evolve.labels import batch_maps, forward, loss, samples
from lab.cli import status
from lab.supervised import SupervisedConfig, evaluate_kernels, initial_weights, main, train
from mjthread import make_backend, make_tasks
from mjthread.geometry import point_to_cell

SMALL = dict(layers=((2, 3), (3, 2)), kernel_size=5, resolution=16)


def test_fft_forward_is_the_same_network_as_conv2d():
    weights = initial_weights(SupervisedConfig(**SMALL), torch.Generator().manual_seed(0))
    x = torch.rand(3, 2, 16, 16)
    for activation in ("relu", "softmax"):
        h = x
        for layer, w in enumerate(weights):
            h = F.conv2d(h, w, padding=2)
            if layer == 0:
                h = torch.relu(h) if activation == "relu" else torch.softmax(h.flatten(-2), -1).view_as(h)
        assert torch.allclose(forward(weights, x, activation), h, atol=1e-5, rtol=1e-4)


def test_samples_label_the_moved_node_and_its_target():
    backend = make_backend("kinematic", n_nodes=10)
    tasks = make_tasks(backend, 4, moves=2, rng=np.random.default_rng(0))
    inputs, labels = samples(backend, tasks, 16)
    assert inputs.shape == (8, 2, 16, 16) and labels.shape == (8, 2)
    r, c = point_to_cell(tasks.start[np.arange(4), tasks.nodes[:, 0]], 16)
    assert np.array_equal(labels[:4, 0], r * 16 + c)
    r, c = point_to_cell(tasks.targets[:, 1], 16)
    assert np.array_equal(labels[4:, 1], r * 16 + c)
    assert inputs[:4, 0].sum() > 0 and np.array_equal(inputs[:4, 1], inputs[4:, 1])  # the goal is seen at every move


def test_a_training_step_lowers_the_loss_on_a_fixed_batch():
    backend = make_backend("kinematic", n_nodes=10)
    tasks = make_tasks(backend, 16, moves=1, rng=np.random.default_rng(1))
    inputs, labels = samples(backend, tasks, 16)
    x, y = torch.as_tensor(inputs, dtype=torch.float32), torch.as_tensor(labels)
    for activation in ("relu", "softmax"):
        weights = initial_weights(SupervisedConfig(**SMALL), torch.Generator().manual_seed(0))
        optimiser = torch.optim.Adam(weights, lr=1e-2)
        before = loss(weights, x, y, activation)
        for _ in range(5):
            optimiser.zero_grad()
            loss(weights, x, y, activation).backward()
            optimiser.step()
        assert loss(weights, x, y, activation).item() < before.item()


def test_training_is_seeded_and_evaluates_beside_the_baselines():
    backend = make_backend("kinematic", n_nodes=10)
    config = SupervisedConfig(tasks=16, epochs=2, batch=8, **SMALL)
    (a, losses), (b, _) = train(config, backend, out=None), train(config, backend, out=None)
    assert all(np.array_equal(x, y) for x, y in zip(a, b)) and len(losses) == 2
    scores = evaluate_kernels(a, backend, policy=PolicyConfig(activation="relu"), tasks=8, seed=0, moves=1, resolution=16)
    assert {"supervised", "supervised_pick_on_thread", "heuristic", "random", "oracle_cells"} <= set(scores)
    assert all(s.shape == (8,) for s in scores.values())


def test_masked_loss_is_cross_entropy_over_the_allowed_cells_only():
    backend = make_backend("kinematic", n_nodes=10)
    tasks = make_tasks(backend, 6, moves=1, rng=np.random.default_rng(2))
    rasters, labels = samples(backend, tasks, 16)
    config = SupervisedConfig(**{**SMALL, "layers": ((4, 3), (3, 2))}, inputs=("current", "goal", "current_only", "goal_only"),
                              pick_on_thread=True, place_on_goal=True)
    x, mask = batch_maps(config.policy_config, torch.as_tensor(rasters))
    assert x.shape == (6, 4, 16, 16) and mask.shape == (6, 2, 256)
    assert torch.equal(mask[:, 0], torch.as_tensor(rasters[:, 0]).flatten(1) > 0)
    weights = initial_weights(config, torch.Generator().manual_seed(0))
    y = torch.as_tensor(labels)
    logits = forward(weights, x, "relu").flatten(-2)
    expected = []
    for b in range(6):
        for m in range(2):
            allowed = mask[b, m].clone()
            allowed[y[b, m]] = True
            log_p = torch.log_softmax(logits[b, m][allowed], 0)
            expected.append(-log_p[allowed[:y[b, m]].sum()])
    assert torch.allclose(loss(weights, x, y, "relu", mask), torch.stack(expected).mean(), atol=1e-5)
    assert SupervisedConfig(**SMALL, pick_on_thread=True).policy_config.pick_on_thread


def test_command_line_writes_json(tmp_path):
    out = tmp_path / "s.json"
    assert main(["--tasks", "8", "--epochs", "1", "--eval-tasks", "4", "--backend-option", "n_nodes=10",
                 "--layers", "2,2", "2,2", "--kernel-size", "3", "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["eval_tasks"] == 4 and len(result["scores"]["supervised"]) == 4 and len(result["losses"]) == 1
    assert result["config"]["layers"] == [[2, 2], [2, 2]] and result["config"]["backend_options"] == {"n_nodes": 10}
    assert result["config"]["backend"] == "kinematic"
    bad = lambda argv: status(lambda: main(argv), "python -m lab.supervised")
    assert bad(["--tasks", "0"]) == 2 and not list(tmp_path.glob("*.tmp"))
    assert bad(["--tasks", "8", "--backend-option", "n_nodes=10", "--backend-option", "render_scale=2"]) == 2  # a mujoco option
    assert bad(["--tasks", "8", "--inputs", "current", "goal", "goal_only"]) == 2  # layers take 2 maps


def test_command_line_trains_on_the_cable(tmp_path):
    out = tmp_path / "s.json"
    assert main(["--backend", "mujoco", "--tasks", "3", "--epochs", "1", "--eval-tasks", "3", "--backend-option", "n_nodes=12",
                 "--layers", "2,2", "--kernel-size", "3", "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["config"]["backend"] == "mujoco" and len(result["scores"]["supervised"]) == 3
    assert result["oracle"]["mean"] < result["random"]["mean"]
