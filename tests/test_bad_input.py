"""The bad-input matrix: every command and the public API, given bad input, answers with one
line (exit 2) or one ValueError naming the argument, and leaves the file system as it was."""

import dataclasses
import importlib
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

import evolve
import mjthread
from evolve.cli import main as evolve_main
from evolve.config import TrainConfig
from evolve.policy import PolicyConfig
from evolve.actors import checked_move, counterparts, thread_model
from evolve.policy import cnn_forward, decode
from evolve.run import Run
from mjthread.trace import Trace, trace
from lab.cli import status as lab_status
from mjthread.cli import main as mjthread_main
from conftest import TINY

TINY_FLAGS = ["train", "--backend", "kinematic", "--population", "4", "--generations", "2", "--set", "tasks=3", "--set", "eval_tasks=8",
              "--set", "layers=[[2,2],[2,2]]", "--set", "kernel_size=5", "--set", "backend_options.n_nodes=10", "--out", "new", "--quiet"]
"""`evolve train` of the tiny run into new/."""
SHELVED = Path(evolve.__file__).parent / "shelf" / "improved-one-step-s0.json"
NO_CUDA = pytest.mark.skipif(torch.cuda.is_available(), reason="this row is about a machine without CUDA")


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished tiny run, copied by each row that needs one."""
    run = Run.create(tmp_path_factory.mktemp("template") / "run", TrainConfig.from_dict(TINY))
    run.train(out=None)
    return run.folder


def snapshot(root: Path) -> dict:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None) for p in sorted(root.rglob("*"))}


def edit_json(path: Path, change) -> None:
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


def policy_file(work: Path, change) -> str:
    """A copy of a shelf policy, changed by `change`, as work/p.json."""
    shutil.copy(SHELVED, work / "p.json")
    edit_json(work / "p.json", change)
    return "p.json"


SOLVE = ["solve", "--policy", "improved-one-step-s0", "--start", "random"]
"""`evolve solve` of a shelf policy from a random start; a row adds the goal."""


def picture(work: Path, pixels) -> str:
    """A grey picture of `pixels` (H, W) as work/g.png."""
    from mjthread.files import write_image

    write_image(work / "g.png", np.repeat(np.asarray(pixels, np.uint8)[..., None], 3, axis=2))
    return "g.png"


def one_stroke(nodes: int, x: float = 0.0) -> np.ndarray:
    """A 480-pixel picture of a straight vertical stroke `nodes` spacings long at x."""
    from mjthread.render import line_drawing
    from mjthread.shapes import named_shape

    return line_drawing(named_shape("line", nodes, 2 / 48, np.radians(30), pose=(x, 0.0, 90.0)), 480, 6.0)[..., 0]


def two_strokes() -> np.ndarray:
    return np.minimum(one_stroke(16, -0.5), one_stroke(16, 0.5))


def recorded(work: Path, change, seal: bool = False) -> str:
    """A record of a short `evolve solve` episode, changed by `change` (and sealed anew), as work/e.json."""
    from evolve.solve import _digest

    evolve_main(SOLVE + ["--goal", "shape:u@0,0,0", "--actions", "1", "--record", str(work / "e.json")])
    data = json.loads((work / "e.json").read_text())
    change(data)
    if seal:
        data["digest"] = _digest({k: v for k, v in data.items() if k != "digest"})
    (work / "e.json").write_text(json.dumps(data))
    return "e.json"


def lab_main(module: str):
    """The main of a lab command, run as `python -m` runs it: argv -> exit status."""
    return lambda argv: lab_status(lambda: importlib.import_module(module).main(argv), f"python -m {module}")


# Each row: (name, setup(work, run) -> argv, which main (evolve, mjthread or a lab module), substring the error line must hold).
# `work` is an empty folder (the current directory), `run` a copy of a finished tiny run in it.
CLI = [
    ("unknown preset", lambda w, r: ["train", "--preset", "nope"], "evolve", "unknown preset"),
    ("unknown backend flag", lambda w, r: ["train", "--backend", "rope"], "evolve", "--backend"),
    ("zero population", lambda w, r: ["train", "--population", "0"], "evolve", "--population"),
    ("negative generations", lambda w, r: ["train", "--generations", "-3"], "evolve", "--generations"),
    ("huge population flag", lambda w, r: ["train", "--population", "10000000000"], "evolve", "--population"),
    ("non-integer seed", lambda w, r: ["train", "--seed", "x"], "evolve", "--seed"),
    ("missing config file", lambda w, r: ["train", "--config", "missing.toml"], "evolve", "missing.toml"),
    ("config not TOML", lambda w, r: (w.joinpath("c.toml").write_text("a = = 1"), ["train", "--config", "c.toml"])[1], "evolve", "not valid TOML"),
    ("config not JSON", lambda w, r: (w.joinpath("c.json").write_text("{"), ["train", "--config", "c.json"])[1], "evolve", "not valid JSON"),
    ("config unknown key", lambda w, r: (w.joinpath("c.toml").write_text("colour = 1"), ["train", "--config", "c.toml"])[1], "evolve", "colour"),
    ("config unknown backend", lambda w, r: (w.joinpath("c.toml").write_text('backend = "rope"'), ["train", "--config", "c.toml"])[1], "evolve", "rope"),
    ("threshold nan", lambda w, r: ["train", "--set", "threshold=nan"], "evolve", "threshold"),
    ("threshold inf", lambda w, r: ["train", "--set", "threshold=inf"], "evolve", "threshold"),
    ("threshold negative", lambda w, r: ["train", "--set", "threshold=-1"], "evolve", "threshold"),
    ("threshold a string", lambda w, r: ["train", "--set", "threshold=high"], "evolve", "threshold"),
    ("mutation rate above 1", lambda w, r: ["train", "--set", "mutation_rate=2"], "evolve", "mutation_rate"),
    ("fitness clip nan", lambda w, r: ["train", "--set", "fitness_clip=nan"], "evolve", "fitness_clip"),
    ("distinct elite not a bool", lambda w, r: ["train", "--set", "distinct_elite=3"], "evolve", "distinct_elite"),
    ("pick input on two layers", lambda w, r: ["train", "--set", 'policy.inputs=["current","goal","pick"]',
                                               "--set", "layers=[[3,2],[2,2]]"], "evolve", "one-layer"),
    ("huge population", lambda w, r: ["train", "--set", "population=1000000000"], "evolve", "population"),
    ("generations a float", lambda w, r: ["train", "--set", "generations=1.5"], "evolve", "generations"),
    ("even kernel size", lambda w, r: ["train", "--set", "kernel_size=4"], "evolve", "kernel_size"),
    ("--set without =", lambda w, r: ["train", "--set", "population"], "evolve", "--set"),
    ("backend option unknown", lambda w, r: ["train", "--backend", "kinematic", "--set", "backend_options.bogus=1"], "evolve", "bogus"),
    ("backend option out of range", lambda w, r: ["train", "--backend", "kinematic", "--set", "backend_options.n_nodes=1"], "evolve", "n_nodes"),
    ("backend option nan", lambda w, r: ["train", "--backend", "kinematic", "--set", "backend_options.max_angle=nan"], "evolve", "max_angle"),
    ("backend options not a table", lambda w, r: ["train", "--set", "backend_options=3"], "evolve", "backend_options"),
    ("physics option unknown", lambda w, r: ["train", "--set", "backend_options.stiffness=1"], "evolve", "stiffness"),
    ("device cuda without CUDA", lambda w, r: ["train", "--backend", "kinematic", "--set", 'device="cuda"'], "evolve", "CUDA"),
    ("device unknown", lambda w, r: ["train", "--backend", "kinematic", "--set", 'device="tpu"'], "evolve", "device"),
    ("--device cuda without CUDA", lambda w, r: ["train", "--backend", "kinematic", "--device", "cuda"], "evolve", "CUDA"),
    ("--workers with the local executor", lambda w, r: ["train", "--backend", "kinematic", "--workers", "2"], "evolve", "--workers"),
    ("--workers 0", lambda w, r: ["train", "--executor", "processes", "--workers", "0"], "evolve", "--workers"),
    ("--ray-address without ray", lambda w, r: ["train", "--executor", "processes", "--ray-address", "auto"], "evolve", "--ray-address"),
    ("--chunk-timeout 0", lambda w, r: ["train", "--executor", "processes", "--chunk-timeout", "0"], "evolve", "--chunk-timeout"),
    ("executor unknown", lambda w, r: ["train", "--executor", "slurm"], "evolve", "--executor"),
    ("policy input unknown", lambda w, r: ["train", "--set", 'policy.inputs=["nope"]'], "evolve", "inputs"),
    ("policy activation unknown", lambda w, r: ["train", "--set", 'policy.activation="tanh"'], "evolve", "activation"),
    ("inputs and layers disagree", lambda w, r: ["train", "--set", 'policy.inputs=["current","goal","x"]'], "evolve", "layers"),
    ("policy mask not a bool", lambda w, r: ["train", "--set", "policy.pick_on_thread=1"], "evolve", "pick_on_thread"),
    ("out is an existing run", lambda w, r: ["train", "--backend", "kinematic", "--out", "run"], "evolve", "already holds a run"),
    ("out is a file", lambda w, r: (w.joinpath("f").write_text("x"), ["train", "--backend", "kinematic", "--out", "f"])[1], "evolve", "is a file"),
    ("resume without out", lambda w, r: ["train", "--resume"], "evolve", "--out"),
    ("resume a missing folder", lambda w, r: ["train", "--resume", "--out", "nowhere"], "evolve", "not a run folder"),
    ("resume with a changed flag", lambda w, r: ["train", "--resume", "--out", "run", "--seed", "3"], "evolve", "--seed"),
    ("resume with --set", lambda w, r: ["train", "--resume", "--out", "run", "--set", "seed=3"], "evolve", "--set"),
    ("resume a finished run", lambda w, r: ["train", "--resume", "--out", "run"], "evolve", "finished"),
    ("resume to fewer generations", lambda w, r: ["train", "--resume", "--out", "run", "--generations", "1"], "evolve", "already run 2"),
    ("checkpoint not JSON", lambda w, r: (r.joinpath("checkpoint.json").write_text("{"), ["train", "--resume", "--out", "run", "--generations", "3"])[1], "evolve", "corrupt"),
    ("checkpoint foreign format", lambda w, r: (edit_json(r / "checkpoint.json", lambda d: d.update(format="x")), ["train", "--resume", "--out", "run", "--generations", "3"])[1], "evolve", "not an evolve checkpoint"),
    ("checkpoint negative generation", lambda w, r: (edit_json(r / "checkpoint.json", lambda d: d.update(generation=-1)), ["train", "--resume", "--out", "run", "--generations", "3"])[1], "evolve", "generation"),
    ("checkpoint negative slot", lambda w, r: (edit_json(r / "checkpoint.json", lambda d: d["population"][0].__setitem__(0, -1)), ["train", "--resume", "--out", "run", "--generations", "3"])[1], "evolve", "indices"),
    ("checkpoint of another run", lambda w, r: (edit_json(r / "checkpoint.json", lambda d: d["config"].update(seed=9)), ["train", "--resume", "--out", "run", "--generations", "3"])[1], "evolve", "another run"),
    ("checkpoint bad rng", lambda w, r: (edit_json(r / "checkpoint.json", lambda d: d["rng"]["ga"].update(bit_generator="Evil")), ["train", "--resume", "--out", "run", "--generations", "3"])[1], "evolve", "bit generator"),
    ("config.json corrupt", lambda w, r: (r.joinpath("config.json").write_text("[]"), ["train", "--resume", "--out", "run", "--generations", "3"])[1], "evolve", "config.json"),
    ("log line without keys", lambda w, r: (r.joinpath("log.jsonl").write_text('{"generation": 0}\n'), ["train", "--resume", "--out", "run", "--generations", "3"])[1], "evolve", "log.jsonl line 1"),
    ("evaluate a missing folder", lambda w, r: ["evaluate", "nowhere"], "evolve", "not a run folder"),
    ("evaluate zero tasks", lambda w, r: ["evaluate", "run", "--tasks", "0"], "evolve", "--tasks"),
    ("evaluate a corrupt best.json", lambda w, r: (r.joinpath("best.json").write_text("{"), ["evaluate", "run"])[1], "evolve", "best.json"),
    ("evaluate a foreign best.json", lambda w, r: (r.joinpath("best.json").write_text('{"format": "x"}'), ["evaluate", "run"])[1], "evolve", "best.json"),
    ("figures with a bad log", lambda w, r: (r.joinpath("log.jsonl").write_text('{"best": 1}\n'), ["figures", "run", "--out", "figs"])[1], "evolve", "log.jsonl"),
    ("figures with a malformed final.json", lambda w, r: (r.joinpath("final.json").write_text('{"scores": 3}'), ["figures", "run", "--out", "figs"])[1], "evolve", "final.json"),
    ("figures with final.json not JSON", lambda w, r: (r.joinpath("final.json").write_text("nan]"), ["figures", "run", "--out", "figs"])[1], "evolve", "final.json"),
    ("figures of a missing run", lambda w, r: ["figures", "nowhere", "--out", "figs"], "evolve", "not a run folder"),
    ("video fps zero", lambda w, r: ["video", "run", "--fps", "0", "--out", "v.mp4"], "evolve", "--fps"),
    ("video fps nan", lambda w, r: ["video", "run", "--fps", "nan", "--out", "v.mp4"], "evolve", "--fps"),
    ("video unknown format", lambda w, r: ["video", "run", "--out", "v.avi"], "evolve", ".mp4"),
    ("video of a missing run into new folders", lambda w, r: ["video", "nowhere", "--out", "newdir/deeper/v.mp4"], "evolve", "not a run folder"),
    ("video of a corrupt run", lambda w, r: (r.joinpath("best.json").write_text("{"), ["video", "run", "--out", "v.gif"])[1], "evolve", "best.json"),
    ("tasks zero columns", lambda w, r: ["tasks", "--columns", "0", "--out", "t.png"], "mjthread", "--columns"),
    ("tasks zero count", lambda w, r: ["tasks", "--count", "0", "--out", "t.png"], "mjthread", "--count"),
    ("tasks unknown backend", lambda w, r: ["tasks", "--backend", "rope", "--out", "t.png"], "mjthread", "rope"),
    ("tasks threshold nan", lambda w, r: ["tasks", "--threshold", "nan", "--out", "t.png"], "mjthread", "threshold"),
    ("tasks unknown picture format", lambda w, r: ["tasks", "--out", "t.txt"], "mjthread", "--out"),
    ("tasks unknown goals", lambda w, r: ["tasks", "--goals", "circle", "--out", "t.png"], "mjthread", "--goals"),
    ("a --set the backend refuses", lambda w, r: ["train", "--backend", "kinematic", "--set", "backend_options.n_nodes=100000000"],
     "evolve", "--set backend_options.n_nodes=100000000"),
    ("config of another suffix", lambda w, r: (w.joinpath("c.yaml").write_text("seed = 1"), ["train", "--config", "c.yaml"])[1], "evolve", "c.yaml"),
    ("empty preset", lambda w, r: ["train", "--preset", "", "--out", "new"], "evolve", "preset"),
    ("shelve under an empty name", lambda w, r: ["shelve", "run", "--name", "", "--out", "shelf"], "evolve", "--name"),
    ("resume with garbage kernels", lambda w, r: (r.joinpath("best_kernels.npz").write_bytes(b"x"), ["train", "--resume", "--out", "run", "--generations", "3"])[1],
     "evolve", "best_kernels.npz"),
    ("a bad device beside a --set", lambda w, r: ["train", "--backend", "kinematic", "--device", "tpu", "--set", "seed=1"], "evolve", "device 'tpu'"),
    ("final.json with no moves", lambda w, r: (edit_json(r / "final.json", lambda d: d.update(moves=0)), ["evaluate", "run"])[1], "evolve", "final.json"),
    ("compare with an empty --policy", lambda w, r: ["compare", "run", "--policy", "", "--video", "c.gif"], "evolve", "--policy"),
    ("shelve citing a missing results file", lambda w, r: ["shelve", "run", "--out", "shelf", "--results", "gone.json"], "evolve", "--results"),
    ("train an infinite --set", lambda w, r: ["train", "--backend", "kinematic", "--set", "cppn.weight_range=inf", "--out", "new"],
     "evolve", "--set cppn.weight_range=inf"),
    ("train a --set that breaks the network", lambda w, r: ["train", "--backend", "kinematic", "--set", "kernel_size=4", "--out", "new"],
     "evolve", "--set kernel_size=4"),
    ("train float layers", lambda w, r: ["train", "--backend", "kinematic", "--set", "layers=[[2.5, 2]]", "--out", "new"], "evolve", "layers"),
    ("train into an empty --out", lambda w, r: ["train", "--backend", "kinematic", "--out", ""], "evolve", "--out"),
    ("train random goals without actions", lambda w, r: ["train", "--backend", "kinematic", "--goals", "random", "--out", "new"],
     "evolve", "actions"),
    ("train an unknown stop rule", lambda w, r: ["train", "--backend", "kinematic", "--set", "policy.stop=maybe", "--out", "new"],
     "evolve", "stop"),
    ("train an unknown fitness", lambda w, r: ["train", "--backend", "kinematic", "--set", "fitness=best", "--out", "new"], "evolve", "fitness"),
    ("train too many actions", lambda w, r: ["train", "--backend", "kinematic", "--actions", "5000", "--out", "new"], "evolve", "--actions"),
    ("resume with a corrupt environment.json", lambda w, r: (r.joinpath("environment.json").write_text("[1]"),
                                                             ["train", "--out", "run", "--resume", "--generations", "5"])[1],
     "evolve", "environment.json"),
    ("evaluate huge --tasks", lambda w, r: ["evaluate", "run", "--tasks", "10000000"], "evolve", "--tasks"),
    ("evaluate huge --moves", lambda w, r: ["evaluate", "run", "--moves", "1000"], "evolve", "--moves"),
    ("evaluate shapes without actions", lambda w, r: ["evaluate", "run", "--goals", "shapes"], "evolve", "actions"),
    ("evaluate a best.json of another network", lambda w, r: (edit_json(r / "config.json", lambda c: c.update(kernel_size=7)),
                                                               ["evaluate", "run"])[1], "evolve", "kernel"),
    ("evaluate a policy name with a typo", lambda w, r: ["evaluate", "--policy", "improved-one-stp-s0"], "evolve", "did you mean"),
    ("evaluate both a run and a policy", lambda w, r: ["evaluate", "run", "--policy", "improved-one-step-s0"], "evolve", "one of the two"),
    ("evaluate a truncated policy file", lambda w, r: (w.joinpath("p.json").write_text('{"format": "evolve.pol'),
                                                       ["evaluate", "--policy", "p.json"])[1], "evolve", "p.json"),
    ("video huge --panel", lambda w, r: ["video", "run", "--panel", "100000", "--out", "v.mp4"], "evolve", "--panel"),
    ("video huge --tasks", lambda w, r: ["video", "run", "--tasks", "100000", "--out", "v.mp4"], "evolve", "--tasks"),
    ("video an empty --out", lambda w, r: ["video", "run", "--out", ""], "evolve", "--out"),
    ("figures an empty --out", lambda w, r: ["figures", "run", "--out", " "], "evolve", "--out"),
    ("verify an unknown policy", lambda w, r: ["verify", "no-such-policy"], "evolve", "no-such-policy"),
    ("shelve without a shelf folder", lambda w, r: ["shelve", "run"], "evolve", "--out"),
    ("shelve with a name holding a folder", lambda w, r: ["shelve", "run", "--name", "a/b", "--out", "."], "evolve", "--name"),
    ("compare into a video of another format", lambda w, r: ["compare", "run", "--video", "c.avi"], "evolve", "--video"),
    ("compare a run that has not finished", lambda w, r: ((r / "final.json").unlink(), ["compare", "run"])[1], "evolve", "final.json"),
    ("train a --set of layers that do not chain", lambda w, r: TINY_FLAGS + ["--set", "layers=[[2,2],[3,2]]"], "evolve",
     "error: --set layers=[[2,2],[3,2]]: layers: layer 0 gives 2 maps"),
    ("train an unreachable threshold", lambda w, r: TINY_FLAGS + ["--set", "threshold=100"], "evolve", "--set threshold=100: threshold"),
    ("resume a finished run without its checkpoint", lambda w, r: ((r / "checkpoint.json").unlink(), ["train", "--resume", "--out", "run"])[1],
     "evolve", "checkpoint.json is missing"),
    ("shelve citing a results file not JSON", lambda w, r: (w.joinpath("res.json").write_text("{garbage"),
                                                            ["shelve", "run", "--out", "shelf", "--results", "res.json"])[1], "evolve", "--results"),
    ("shelve under a name with a newline", lambda w, r: ["shelve", "run", "--name", "a\nb", "--out", "shelf"], "evolve", "--name"),
    ("evaluate a policy file of a NaN mean", lambda w, r: ["evaluate", "--policy", policy_file(w, lambda d: d["evaluation"]["policy"].update(mean=float("nan")))],
     "evolve", "p.json: evaluation.policy.mean"),
    ("evaluate a policy file short of scores", lambda w, r: ["evaluate", "--policy", policy_file(w, lambda d: d["scores"].update(policy=d["scores"]["policy"][:5]))],
     "evolve", "p.json: scores.policy"),
    ("evaluate a policy file of negative tasks", lambda w, r: ["evaluate", "--policy", policy_file(w, lambda d: d["evaluation"].update(tasks=-3))],
     "evolve", "p.json: evaluation.tasks"),
    ("verify a policy file of a NaN mean", lambda w, r: ["verify", policy_file(w, lambda d: d["evaluation"]["policy"].update(mean=float("nan")))],
     "evolve", "p.json: evaluation.policy.mean"),
    ("study --jobs negative", lambda w, r: ["ablation-one-step", "--jobs", "-3", "--collect", "--runs", "runs2", "--out", "o.json"],
     "lab.study", "--jobs"),
    ("pick_place of a missing run", lambda w, r: ["nowhere"], "lab.pick_place", "nowhere is not a run folder"),
    ("pick_place zero --tasks", lambda w, r: ["run", "--tasks", "0"], "lab.pick_place", "--tasks"),
    ("sweep zero --tasks", lambda w, r: ["--tasks", "0", "--out", "o.json"], "lab.sweep", "--tasks"),
    ("sweep negative --seed", lambda w, r: ["--seed", "-1", "--tasks", "4", "--n-nodes", "10", "--out", "o.json"], "lab.sweep", "--seed"),
    ("transfer negative --seed", lambda w, r: ["run", "--seed", "-1", "--tasks", "4", "--out", "o.json"], "lab.transfer", "--seed"),
    ("resolution zero --tasks", lambda w, r: ["run", "--tasks", "0", "--resolutions", "24", "--out", "o.json"], "lab.resolution", "--tasks"),
    ("resolution negative --tasks", lambda w, r: ["run", "--tasks", "-5", "--resolutions", "24", "--out", "o.json"], "lab.resolution", "--tasks"),
    ("supervised even --kernel-size", lambda w, r: ["--kernel-size", "4", "--tasks", "8", "--out", "o.json"], "lab.supervised", "--kernel-size"),
    ("supervised --layers not integers", lambda w, r: ["--layers", "2,x", "--tasks", "8", "--out", "o.json"], "lab.supervised", "--layers"),
    ("supervised zero --eval-tasks", lambda w, r: ["--eval-tasks", "0", "--tasks", "8", "--epochs", "1", "--layers", "2,2", "--kernel-size", "5",
                                                   "--out", "o.json"], "lab.supervised", "--eval-tasks"),
    ("champions of a missing run", lambda w, r: ["nowhere"], "lab.champions", "nowhere is not a run folder"),
    ("champions of a run without a selection", lambda w, r: ["run"], "lab.champions", "selection"),
    ("train an empty --ray-address", lambda w, r: TINY_FLAGS + ["--executor", "ray", "--ray-address", ""], "evolve", "--ray-address"),
    ("video fps near zero", lambda w, r: ["video", "run", "--fps", "1e-9", "--out", "v.mp4"], "evolve", "--fps"),
    ("evaluate a policy file of an unknown backend", lambda w, r: ["evaluate", "--policy", policy_file(w, lambda d: d["evaluation"].update(backend="rope"))],
     "evolve", "p.json: evaluation.backend"),
    ("evaluate a policy file of an unknown backend option", lambda w, r: ["evaluate", "--policy", policy_file(w, lambda d: d["config"].update(backend_options={"bogus": 1}))],
     "evolve", "p.json: config: backend_options: bogus"),
    ("evaluate a policy file recorded on other backend options",
     lambda w, r: ["evaluate", "--policy", policy_file(w, lambda d: d["evaluation"].update(backend_options={"n_nodes": 16}))],
     "evolve", "p.json: evaluation.backend_options"),
    ("video a policy file of unknown goals", lambda w, r: ["video", "--policy", policy_file(w, lambda d: d["evaluation"].update(goals="circles")),
                                                           "--tasks", "1", "--out", "v.gif"], "evolve", "p.json: evaluation.goals"),
    ("tasks of two backends", lambda w, r: ["tasks", "--backend", "kinematic,mujoco", "--out", "t.png"], "mjthread",
     "python -m mjthread tasks: error: unknown backend"),
    ("train a threshold no task reaches", lambda w, r: TINY_FLAGS + ["--set", "threshold=2.5"], "evolve", "--set threshold=2.5: threshold"),
    ("study --runs a file", lambda w, r: (w.joinpath("runfile").write_text("x"), ["ablation-one-step", "--runs", "runfile", "--collect",
                                                                                   "--out", "o.json"])[1], "lab.study", "--runs"),
    ("study an empty --runs", lambda w, r: ["ablation-one-step", "--runs", "", "--collect", "--out", "o.json"], "lab.study", "--runs"),
    ("study an empty --out", lambda w, r: ["ablation-one-step", "--collect", "--runs", "runs2", "--out", ""], "lab.study", "--out"),
    ("transfer --out under a file", lambda w, r: (w.joinpath("f").write_text("x"), ["run", "--tasks", "4", "--out", "f/o.json"])[1],
     "lab.transfer", "--out"),
    ("transfer --out in a missing folder", lambda w, r: ["run", "--tasks", "4", "--out", "nowhere/o.json"], "lab.transfer", "--out"),
    ("sweep an empty --out", lambda w, r: ["--tasks", "4", "--n-nodes", "10", "--out", ""], "lab.sweep", "--out"),
    ("resolution an empty --out", lambda w, r: ["run", "--resolutions", "24", "--tasks", "4", "--out", ""], "lab.resolution", "--out"),
    ("direct --out a folder", lambda w, r: (w.joinpath("d").mkdir(), ["--generations", "1", "--out", "d"])[1], "lab.direct", "--out"),
    ("champions of a corrupt selection", lambda w, r: (edit_json(r / "final.json", lambda d: d.update(selection={"candidates": "x"})), ["run"])[1],
     "lab.champions", "final.json: the selection record is corrupt"),
    ("collect a --results file not JSON", lambda w, r: (w.joinpath("bad.json").write_text("{garbage"), ["--results", "bad.json"])[1],
     "lab.collect", "--results bad.json"),
    ("collect a plain file as a run", lambda w, r: (w.joinpath("f").write_text("x"), ["run", "f"])[1], "lab.collect", "f is not a run folder"),
    ("curves with an argument", lambda w, r: ["extra"], "lab.curves", "unrecognized arguments"),
    ("train a --ray-address of no port", lambda w, r: TINY_FLAGS + ["--executor", "ray", "--ray-address", "host:notaport"], "evolve", "--ray-address"),
    ("evaluate a policy file of random goals and no actions",
     lambda w, r: ["evaluate", "--policy", policy_file(w, lambda d: d["evaluation"].update(goals="random"))], "evolve", "p.json: evaluation.actions"),
    ("shelve under a name ending in .json", lambda w, r: ["shelve", "run", "--name", "x.json", "--out", "shelf"], "evolve", "--name"),
    ("shelve under a name too long for a file", lambda w, r: ["shelve", "run", "--name", "a" * 300, "--out", "shelf"], "evolve", "--name"),
    # evolve solve: a user's start and goal, and its records
    ("solve without a goal", lambda w, r: ["solve", "--policy", "improved-one-step-s0", "--start", "random"], "evolve", "--goal"),
    ("solve an unknown shape", lambda w, r: SOLVE + ["--goal", "shape:heart"], "evolve", "unknown shape 'heart'"),
    ("solve a shape at a bad pose", lambda w, r: SOLVE + ["--goal", "shape:u@0,0"], "evolve", "x,y,degrees"),
    ("solve a shape off the field", lambda w, r: SOLVE + ["--goal", "shape:line@0.95,0,0"], "evolve", "leaves the field"),
    ("solve a goal that is no spec", lambda w, r: SOLVE + ["--goal", "circle"], "evolve", "--goal 'circle': not a spec"),
    ("solve a state of the wrong size", lambda w, r: (w.joinpath("s.json").write_text("[[0, 0], [0, 0.04]]"), SOLVE + ["--goal", "s.json"])[1],
     "evolve", "must be (32, 2)"),
    ("solve a state off the field", lambda w, r: (w.joinpath("s.json").write_text(json.dumps([[1.5, 0.04 * k] for k in range(32)])),
                                                  SOLVE + ["--goal", "s.json"])[1], "evolve", "outside the field"),
    ("solve a state nested too deeply", lambda w, r: (w.joinpath("s.json").write_text("[" * 100000 + "]" * 100000), SOLVE + ["--goal", "s.json"])[1],
     "evolve", "not a state file"),
    ("solve a goal image that is text", lambda w, r: (w.joinpath("g.png").write_text("hello"), SOLVE + ["--goal", "g.png"])[1],
     "evolve", "not a PNG or JPEG"),
    ("solve a blank goal image", lambda w, r: SOLVE + ["--goal", picture(w, np.full((64, 64), 255))], "evolve", "no thread"),
    ("solve an all-black goal image, dark thread", lambda w, r: SOLVE + ["--goal", picture(w, np.zeros((64, 64)))], "evolve", "no thread"),
    ("solve a goal image too large", lambda w, r: SOLVE + ["--goal", picture(w, np.full((4, 5000), 255))], "evolve", "at most 4096"),
    ("solve a goal drawn in two pieces", lambda w, r: SOLVE + ["--goal", picture(w, two_strokes())], "evolve", "2 separate pieces"),
    ("solve a goal drawn too short", lambda w, r: SOLVE + ["--goal", picture(w, one_stroke(8))], "evolve", "shorter"),
    ("solve a goal image that is a folder", lambda w, r: (w.joinpath("d.png").mkdir(), SOLVE + ["--goal", "d.png"])[1], "evolve", "not a regular file"),
    ("solve a goal image that is a FIFO", lambda w, r: (os.mkfifo(w / "f.png"), SOLVE + ["--goal", "f.png"])[1], "evolve", "not a regular file"),
    ("solve a start that is its goal", lambda w, r: SOLVE + ["--goal", "shape:u@0,0,0", "--start", "shape:u@0,0,0"], "evolve", "same thread"),
    ("solve zero actions", lambda w, r: SOLVE + ["--goal", "random", "--actions", "0"], "evolve", "--actions"),
    ("solve an unknown policy", lambda w, r: ["solve", "--policy", "nope", "--start", "random", "--goal", "random"], "evolve", "no such policy"),
    ("solve into a video of another format", lambda w, r: SOLVE + ["--goal", "random", "--out", "e.avi"], "evolve", "--out"),
    ("solve a record not .json", lambda w, r: SOLVE + ["--goal", "random", "--record", "e.txt"], "evolve", "--record"),
    ("replay beside a --start", lambda w, r: ["solve", "--replay", "e.json", "--start", "random"], "evolve", "--replay"),
    ("replay a missing record", lambda w, r: ["solve", "--replay", "e.json"], "evolve", "e.json"),
    ("replay a FIFO", lambda w, r: (os.mkfifo(w / "e.json"), ["solve", "--replay", "e.json"])[1], "evolve", "not a regular file"),
    ("replay a file that is not a record", lambda w, r: (w.joinpath("e.json").write_text("[]"), ["solve", "--replay", "e.json"])[1],
     "evolve", "not an episode record"),
    ("replay a record nested too deeply", lambda w, r: (w.joinpath("e.json").write_text("[" * 100000 + "]" * 100000),
                                                       ["solve", "--replay", "e.json"])[1], "evolve", "e.json"),
    ("replay a record edited by hand", lambda w, r: ["solve", "--replay", recorded(w, lambda d: d["steps"][0].update(node=3))],
     "evolve", "edited by hand"),
    ("replay a record of another commit", lambda w, r: ["solve", "--replay", recorded(w, lambda d: d.update(commit="abc"), seal=True)],
     "evolve", "recorded at commit abc"),
    ("evaluate a CNN policy on a model", lambda w, r: ["evaluate", "--policy", "improved-one-step-s0", "--model", "cable"], "evolve",
     "not a traced policy"),
    ("evaluate on an unknown model", lambda w, r: ["evaluate", "--policy", "closed-loop-traced-s0", "--model", "rope"], "evolve", "--model"),
    ("replay on another model", lambda w, r: ["solve", "--replay", "e.json", "--model", "cable"], "evolve", "--replay"),
    ("evaluate at a negative margin", lambda w, r: ["evaluate", "--policy", "closed-loop-traced-s0", "--margin", "-0.1"], "evolve", "--margin"),
    ("evaluate a CNN policy at a margin", lambda w, r: ["evaluate", "--policy", "improved-one-step-s0", "--margin", "0.1"], "evolve",
     "not a traced policy"),
    ("evaluate a policy file whose name is a path", lambda w, r: ["evaluate", "--policy", policy_file(w, lambda d: d.update(name="../evil"))],
     "evolve", "plain file name"),
    ("compare with a policy whose name is a path", lambda w, r: ["compare", "run", "--policy", policy_file(w, lambda d: d.update(name="../../x"))],
     "evolve", "plain file name"),
    ("figures of a policy whose name is a path", lambda w, r: ["figures", "--policy", policy_file(w, lambda d: d.update(name="/tmp/x"))],
     "evolve", "plain file name"),
    ("shelve under a shipped policy's name", lambda w, r: ["shelve", "run", "--name", "improved-one-step-s0", "--out", "shelf"], "evolve",
     "shipped policy's name"),
    ("evaluate a policy file that is a FIFO", lambda w, r: (os.mkfifo(w / "p.json"), ["evaluate", "--policy", "p.json"])[1], "evolve",
     "not a regular file"),
    ("evaluate a policy file nested too deeply", lambda w, r: (w.joinpath("p.json").write_text("[" * 100000 + "]" * 100000),
                                                              ["evaluate", "--policy", "p.json"])[1], "evolve", "nested too deeply"),
    ("resume a run whose checkpoint is a FIFO", lambda w, r: ((r / "checkpoint.json").unlink(), os.mkfifo(r / "checkpoint.json"),
                                                             ["train", "--resume", "--out", "run", "--generations", "3"])[2],
     "evolve", "not a regular file"),
    ("replay a record of another policy", lambda w, r: ["solve", "--replay", recorded(w, lambda d: d.update(policy="improved-one-step-s1"), seal=True)],
     "evolve", "is not the one that played it"),
    # work too large in combination, each option within its own bound: refused before anything is simulated or made
    ("video of the most tasks at the largest panel", lambda w, r: ["video", "run", "--tasks", "1000", "--panel", "2048",
                                                                   "--out", "out/v.gif"], "evolve", "GiB"),
    ("video of the most frames", lambda w, r: ["video", "run", "--tasks", "1000", "--frames-per-move", "1000", "--hold", "1000",
                                               "--out", "v.mp4"], "evolve", "--frames-per-move"),
    ("solve video of the most actions", lambda w, r: SOLVE + ["--goal", "random", "--actions", "1000", "--out", "out/s.gif"], "evolve",
     "--actions with --out"),
    ("tasks picture of the largest size and count", lambda w, r: ["tasks", "--count", "10000", "--size", "4096", "--out", "t.png"],
     "mjthread", "--count 10000 panels of --size 4096"),
    ("kinematic sub-step of 10^12 steps a drag", lambda w, r: ["train", "--backend", "kinematic", "--set", "backend_options.substep=1e-12"],
     "evolve", "substep"),
    ("cable time step of 10^9 steps a move", lambda w, r: ["train", "--set", "backend_options.timestep=1e-9"], "evolve", "physics steps"),
    ("cable render scale of a gigapixel", lambda w, r: ["train", "--set", "backend_options.render_scale=100000"], "evolve", "render_scale"),
    ("unknown shape in --shapes", lambda w, r: ["evaluate", "--policy", "improved-one-step-s0", "--goals", "shapes", "--actions", "2",
                                                 "--shapes", "u,heart"], "evolve", "--shapes"),
    ("--shapes without shape goals", lambda w, r: ["evaluate", "--policy", "improved-one-step-s0", "--shapes", "u"], "evolve",
     "not shapes"),
    ("train --shapes without shape goals", lambda w, r: ["train", "--backend", "kinematic", "--shapes", "u", "--out", str(w / "t")],
     "evolve", "not shapes"),
    ("train with an unknown shape", lambda w, r: ["train", "--backend", "kinematic", "--goals", "shapes", "--actions", "2",
                                                   "--shapes", "u,heart", "--out", str(w / "t")], "evolve", "--shapes"),
    ("--verify beyond its range", lambda w, r: ["evaluate", "--policy", "closed-loop-traced-shift-k16-s0", "--verify", "129"], "evolve",
     "--verify"),
    ("--checks of none", lambda w, r: ["evaluate", "--policy", "closed-loop-traced-shift-k16-s0", "--checks", "0"], "evolve",
     "--checks"),
    ("--verify on a CNN policy", lambda w, r: ["evaluate", "--policy", "improved-one-step-s0", "--verify", "2"], "evolve",
     "not a traced policy"),
    ("--smooth beyond its range", lambda w, r: ["evaluate", "--policy", "closed-loop-traced-shift-k16-s0", "--smooth", "65"], "evolve",
     "--smooth"),
    ("--track on a CNN policy", lambda w, r: ["evaluate", "--policy", "improved-one-step-s0", "--track"], "evolve", "not a traced policy"),
    # every check before the first write
    ("video goals without actions, into a new folder", lambda w, r: ["video", "run", "--goals", "random", "--actions", "0",
                                                                     "--out", "new/v.gif"], "evolve", "--goals random"),
    ("extending a run whose environment.json is broken", lambda w, r: (r.joinpath("environment.json").write_text("[]"),
                                                                       ["train", "--resume", "--out", "run", "--generations", "5"])[1],
     "evolve", "environment.json"),
    ("config file that is a FIFO", lambda w, r: (os.mkfifo(w / "c.toml"), ["train", "--config", "c.toml"])[1], "evolve", "not a regular file"),
    ("config file nested too deeply", lambda w, r: (w.joinpath("c.json").write_text("[" * 100000 + "]" * 100000),
                                                    ["train", "--config", "c.json"])[1], "evolve", "nested too deeply"),
    # configs that cannot train
    ("traced policy with Lamarckian tuning", lambda w, r: ["train", "--preset", "closed-loop-traced", "--set", "lamarck.steps=1",
                                                          "--out", "new"], "evolve", "lamarck.steps"),
    ("chunk timeout too short to start a worker", lambda w, r: ["train", "--executor", "processes", "--chunk-timeout", "1"], "evolve",
     "--chunk-timeout"),
    # lab commands
    ("lab study into a file that is not its results", lambda w, r: (w.joinpath("o.json").write_text('{"a": 1}'),
                                                                    ["one-step-search", "--collect", "--out", "o.json", "--runs", "none"])[1],
     "lab.study", "holds no results of study one-step-search"),
    ("lab cable model of data nested too deeply", lambda w, r: (w.joinpath("d.json").write_text("[" * 100000 + "]" * 100000),
                                                                w.joinpath("d.npz").write_bytes(b"x"), ["--data", "d.npz"])[2],
     "lab.cable_model", "nested too deeply"),
    ("lab cable model of data that is not its own", lambda w, r: (w.joinpath("d.json").write_text("{}"), np.savez(w / "d.npz", a=np.zeros(2)),
                                                                  ["--data", "d.npz"])[2], "lab.cable_model", "not lab.cable_data's output"),
    ("lab collect of a run with a FIFO log", lambda w, r: ((r / "log.jsonl").unlink(), os.mkfifo(r / "log.jsonl"), ["run"])[2],
     "lab.collect", "not a regular file"),
]


BROKEN_FILES = {  # file of a run folder -> (how it is broken, what the error line names)
    "config.json not JSON": (lambda r: r.joinpath("config.json").write_text("{"), "config.json"),
    "config.json a list": (lambda r: r.joinpath("config.json").write_text("[1]"), "config.json"),
    "config.json of another network": (lambda r: edit_json(r / "config.json", lambda c: c.update(kernel_size=7)), "kernel"),
    "config.json with an unknown key": (lambda r: edit_json(r / "config.json", lambda c: c.update(colour=1)), "colour"),
    "best.json not JSON": (lambda r: r.joinpath("best.json").write_text("{"), "best.json"),
    "best.json of another format": (lambda r: r.joinpath("best.json").write_text('{"format": "evolve.policy/1"}'), "best.json"),
    "best.json with a CPPN short": (lambda r: edit_json(r / "best.json", lambda b: b["cppns"].pop()), "best.json"),
    "log.jsonl corrupt": (lambda r: r.joinpath("log.jsonl").write_text("{\n"), "log.jsonl"),
    "final.json without scores": (lambda r: r.joinpath("final.json").write_text('{"tasks": 3}'), "final.json"),
    "environment.json not an object": (lambda r: r.joinpath("environment.json").write_text("[]"), "environment.json"),
    "best_kernels.npz garbage": (lambda r: r.joinpath("best_kernels.npz").write_bytes(b"not a zip"), "best_kernels.npz"),
    "log.jsonl a FIFO": (lambda r: ((r / "log.jsonl").unlink(), os.mkfifo(r / "log.jsonl")), "log.jsonl: not a regular file"),
    "best.json a FIFO": (lambda r: ((r / "best.json").unlink(), os.mkfifo(r / "best.json")), "best.json: not a regular file"),
    "best_kernels.npz a FIFO": (lambda r: ((r / "best_kernels.npz").unlink(), os.mkfifo(r / "best_kernels.npz")),
                                "best_kernels.npz: not a regular file"),
    "checkpoint.json of another run": (lambda r: edit_json(r / "checkpoint.json", lambda d: d.update(run_id="0" * 32)),
                                       "checkpoint.json belongs to another run"),
    "final.json of another run": (lambda r: edit_json(r / "final.json", lambda d: d.update(run_id="0" * 32)), "final.json belongs to another run"),
    "best_kernels.npz of another network": (lambda r: np.savez(r / "best_kernels.npz", layer0=np.zeros((2, 2, 3, 3))), "best_kernels.npz"),
    "log.jsonl empty": (lambda r: r.joinpath("log.jsonl").write_text(""), "log.jsonl"),
    "log.jsonl out of order": (lambda r: r.joinpath("log.jsonl").write_text("".join(reversed(r.joinpath("log.jsonl").read_text().splitlines(True)))), "log.jsonl"),
    "log.jsonl NaN best": (lambda r: r.joinpath("log.jsonl").write_text(r.joinpath("log.jsonl").read_text().replace('"best": ', '"best": NaN, "x": ', 1)), "log.jsonl"),
    "final.json of other moves": (lambda r: edit_json(r / "final.json", lambda d: d.update(moves=3)), "final.json"),
    "final.json scores too short": (lambda r: edit_json(r / "final.json", lambda d: d["scores"].update(policy=d["scores"]["policy"][:3])), "final.json"),
    "best_kernels.npz NaN": (lambda r: np.savez(r / "best_kernels.npz", **{k: v * np.nan for k, v in np.load(r / "best_kernels.npz").items()}), "best_kernels.npz"),
    "final.json of a negative seed": (lambda r: edit_json(r / "final.json", lambda d: d.update(seed=-1)), "final.json is not this run's final evaluation: seed"),
    "final.json of a share above 1": (lambda r: edit_json(r / "final.json", lambda d: d.update(no_manipulation=5.0)), "final.json is not this run's final evaluation: no_manipulation"),
    "final.json of negative seconds": (lambda r: edit_json(r / "final.json", lambda d: d.update(training_seconds=-5)), "final.json is not this run's final evaluation: training_seconds"),
    "final.json of a NaN baseline": (lambda r: edit_json(r / "final.json", lambda d: d["heuristic"].update(mean=float("nan"))), "final.json is not this run's final evaluation: heuristic.mean"),
    "environment.json of wrong types": (lambda r: edit_json(r / "environment.json", lambda d: d.update(cpu=5, torch_threads="x")), "environment.json: cpu"),
    "best_kernels.npz complex": (lambda r: np.savez(r / "best_kernels.npz", **{k: v + 0j for k, v in np.load(r / "best_kernels.npz").items()}), "best_kernels.npz"),
    "final.json of a negative score": (lambda r: edit_json(r / "final.json", lambda d: d["scores"]["policy"].__setitem__(0, -5.0)), "final.json is not this run's final evaluation: scores.policy"),
    "final.json of other goals": (lambda r: edit_json(r / "final.json", lambda d: d.update(goals="shapes")), "final.json is not this run's final evaluation: goals"),
    "final.json of other actions": (lambda r: edit_json(r / "final.json", lambda d: d.update(actions=5)), "final.json is not this run's final evaluation: actions"),
    "final.json without a baseline's scores": (lambda r: edit_json(r / "final.json", lambda d: d["scores"].pop("heuristic")), "final.json is not this run's final evaluation: scores.heuristic"),
}
"""Every file a RUN folder's reader checks before anything is written."""
READERS = {"evaluate": ["evaluate", "run"], "video": ["video", "run", "--out", "v.gif"],
           "figures": ["figures", "run", "--out", "figs"], "shelve": ["shelve", "run", "--out", "shelf"],
           "compare": ["compare", "run", "--video", "c.gif"]}
CLI += [(f"{command} with {broken}", (lambda b, a: lambda w, r: (b(r), a)[1])(damage, argv), "evolve", named)
        for command, argv in READERS.items() for broken, (damage, named) in BROKEN_FILES.items()]


@pytest.mark.parametrize("name, setup, which, match", [pytest.param(*row, id=row[0], marks=[NO_CUDA] if "CUDA" in row[3] else [])
                                                       for row in CLI])
def test_bad_command_line_input(tmp_path, monkeypatch, capsys, finished, name, setup, which, match):
    shutil.copytree(finished, tmp_path / "run")
    monkeypatch.chdir(tmp_path)
    argv = setup(tmp_path, tmp_path / "run")
    capsys.readouterr()
    before = snapshot(tmp_path)
    main = {"evolve": evolve_main, "mjthread": mjthread_main}.get(which) or lab_main(which)
    code = main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2, captured.err
    assert len(lines) == 1 and "error" in lines[0] and match in lines[0], lines
    assert "Traceback" not in captured.err and captured.out == ""
    assert snapshot(tmp_path) == before


backend = mjthread.make_backend("kinematic", n_nodes=10)
states = backend.random_states(2, np.random.default_rng(0))
tasks = mjthread.make_tasks(backend, 2, moves=1, rng=np.random.default_rng(0))
ensemble = evolve.Ensemble.random(np.random.default_rng(0), evolve.Architecture(((2, 2), (2, 2)), 5))
kernels = [k[None] for k in ensemble.kernels()]
observations = np.zeros((2, 2, 12, 12))

def shelved(change) -> evolve.Policy:
    """The shelf policy SHELVED, read after `change` to its description."""
    data = json.loads(SHELVED.read_text())
    change(data)
    return evolve.Policy.from_dict(data, "p.json")


def deep_cppn(depth: int) -> dict:
    """A CPPN description whose tree is `depth` hidden nodes deep."""
    tree = {"input": "x"}
    for _ in range(depth):
        tree = {"op": "sin", "weights": [1.0, 1.0], "children": [tree, {"input": "y"}]}
    return {"tree": tree, "scale": [1.0] * 4, "shift": [0.0] * 4}


API = [
    ("backend name a list", lambda: mjthread.make_backend(["kinematic"]), "unknown backend"),
    ("backend unknown option", lambda: mjthread.make_backend("kinematic", bogus=1), "bogus"),
    ("backend too few nodes", lambda: mjthread.make_backend("kinematic", n_nodes=1), "n_nodes"),
    ("backend extensible not a bool", lambda: mjthread.make_backend("kinematic", extensible="yes"), "extensible"),
    ("tasks from a backend name", lambda: mjthread.make_tasks("kinematic", 4, moves=1, rng=np.random.default_rng(0)), "backend"),
    ("tasks from an int rng", lambda: mjthread.make_tasks(backend, 4, moves=1, rng=0), "rng"),
    ("tasks count zero", lambda: mjthread.make_tasks(backend, 0, moves=1, rng=np.random.default_rng(0)), "count"),
    ("tasks moves zero", lambda: mjthread.make_tasks(backend, 2, moves=0, rng=np.random.default_rng(0)), "moves"),
    ("tasks threshold nan", lambda: mjthread.make_tasks(backend, 2, moves=1, rng=np.random.default_rng(0), threshold=float("nan")), "threshold"),
    ("apply NaN states", lambda: backend.apply(np.full((1, 10, 2), np.nan), np.array([0]), np.zeros((1, 2))), "states"),
    ("apply states outside the field", lambda: backend.apply(states * 5, np.array([0, 0]), np.zeros((2, 2))), "states"),
    ("apply node out of range", lambda: backend.apply(states, np.array([0, 10]), np.zeros((2, 2))), "node"),
    ("apply float nodes", lambda: backend.apply(states, np.array([0.5, 1.0]), np.zeros((2, 2))), "node"),
    ("apply target shape", lambda: backend.apply(states, np.array([0, 1]), np.zeros((2, 3))), "target"),
    ("apply infinite target", lambda: backend.apply(states, np.array([0, 1]), np.full((2, 2), np.inf)), "target"),
    ("rasterize NaN", lambda: mjthread.rasterize(np.full((3, 2), np.nan)), "states"),
    ("rasterize resolution zero", lambda: mjthread.rasterize(states, 0), "resolution"),
    ("distance shapes differ", lambda: mjthread.distance(states, states[:, :5]), "distance"),
    ("forward with zero tasks", lambda: evolve.cnn_forward(kernels, np.zeros((0, 2, 12, 12))), "observations"),
    ("forward on cuda without CUDA", lambda: evolve.cnn_forward(kernels, observations, device="cuda"), "CUDA"),
    ("forward on an unknown device", lambda: evolve.cnn_forward(kernels, observations, device="abacus"), "device"),
    ("forward kernels as one array", lambda: evolve.cnn_forward(kernels[0], observations), "kernels"),
    ("forward NaN kernels", lambda: evolve.cnn_forward([k * np.nan for k in kernels], observations), "kernels"),
    ("forward NaN observations", lambda: evolve.cnn_forward(kernels, observations * np.nan), "observations"),
    ("forward strings", lambda: evolve.cnn_forward(kernels, "abc"), "observations"),
    ("forward unknown activation", lambda: evolve.cnn_forward(kernels, observations, activation="tanh"), "activation"),
    ("decode maps shape", lambda: evolve.decode(np.zeros((2, 3, 8, 8)), states), "maps"),
    ("ensemble JSON broken", lambda: evolve.Ensemble.from_json("{"), "ensemble JSON"),
    ("policy inputs empty", lambda: PolicyConfig(inputs=[]), "inputs"),
    ("config wrong type", lambda: TrainConfig.from_dict({"population": "x"}), "population"),
    ("config unknown goals", lambda: TrainConfig.from_dict({"goals": "circles"}), "goals"),
    ("config float population", lambda: TrainConfig.from_dict({"population": 8.0}), "population"),
    ("config NaN threshold", lambda: TrainConfig.from_dict({"threshold": float("nan")}), "threshold"),
    ("config bool generations", lambda: TrainConfig.from_dict({"generations": True}), "generations"),
    ("config negative actions", lambda: TrainConfig.from_dict({"actions": -1}), "actions"),
    ("tasks physics without settle", lambda: mjthread.make_tasks(backend, 2, moves=1, rng=np.random.default_rng(0), physics=object()), "physics"),
    ("draw unknown goals", lambda: backend.draw(2, np.random.default_rng(0), "circles"), "goals"),
    ("draw from an int rng", lambda: backend.draw(2, 0), "rng"),
    ("draw count zero", lambda: backend.draw(0, np.random.default_rng(0)), "count"),
    ("settle NaN states", lambda: backend.settle(np.full((1, 10, 2), np.nan)), "states"),
    ("settle states of another thread", lambda: backend.settle(states[:, :5]), "states"),
    ("backend huge thread", lambda: mjthread.make_backend("kinematic", n_nodes=10**12), "n_nodes"),
    ("score batches that do not match", lambda: mjthread.task_score(states, states, states[:1].repeat(3, 0)), "goal"),
    ("score order_free a string", lambda: mjthread.task_score(states, states, states, order_free="yes"), "order_free"),
    ("distance to infinity", lambda: mjthread.distance(states, np.full_like(states, np.inf)), "distance"),
    ("render a huge picture", lambda: backend.render(states, size=10**6), "size"),
    ("shapes beyond memory", lambda: backend.shape_states(10**10, np.random.default_rng(0)), "count"),
    ("tasks beyond memory", lambda: mjthread.make_tasks(backend, 10**10, moves=1, rng=np.random.default_rng(0)), "count"),
    ("random ensemble of a string architecture", lambda: evolve.Ensemble.random(np.random.default_rng(0), "big"), "architecture"),
    ("random ensemble from an int", lambda: evolve.Ensemble.random(0), "rng"),
    ("input maps of an unknown name", lambda: evolve.input_maps(observations[:, 0], observations[:, 0], ("current", "bogus")), "input_maps"),
    ("input maps that do not broadcast", lambda: evolve.input_maps(observations[:, 0], observations[:1, 0].repeat(3, 0)), "input_maps"),
    ("decode negative snap", lambda: evolve.decode(np.zeros((2, 2, 8, 8)), states, snap=-1), "snap"),
    ("decode mask of another shape", lambda: evolve.decode(np.zeros((2, 2, 8, 8)), states, pick_mask=np.ones(3, bool)), "pick_mask"),
    ("cnn method unknown", lambda: evolve.cnn_forward(kernels, observations, method="winograd"), "method"),
    ("policy of an int", lambda: evolve.load_policy(123), "policy"),
    ("run folder empty", lambda: Run.create("", TrainConfig.from_dict(TINY)), "run folder"),
    ("run config a dict", lambda: Run.create("r", TINY), "config"),
    ("run folder None", lambda: Run.open(None), "run folder"),
    ("kernel size at resolution 0", lambda: ensemble.architecture.kernel_size_at(0), "resolution"),
    ("per_layer of a list", lambda: ensemble.architecture.per_layer([1, 2]), "per_layer"),
    ("kernels of a float size", lambda: ensemble.kernels(size=4.5), "size"),
    ("observe at a huge resolution", lambda: backend.observe(states, 10**6), "resolution"),
    ("manipulation images of a string node", lambda: backend.manipulation_images(states[0], "a", np.zeros(2), count=2), "node"),
    ("manipulation images of a node past the end", lambda: backend.manipulation_images(states[0], 99, np.zeros(2), count=2), "node"),
    ("input maps of no names", lambda: evolve.input_maps(observations[:, 0], observations[:, 0], []), "input_maps"),
    ("decode NaN maps", lambda: evolve.decode(np.full((2, 2, 8, 8), np.nan), states), "maps"),
    ("cppn nested too deep", lambda: evolve.CPPN.from_dict(deep_cppn(5000)), "nested too deep"),
    ("rasterize segments a string", lambda: mjthread.rasterize(states, segments="yes"), "segments"),
    ("rasterize complex states", lambda: mjthread.rasterize(states + 0j), "states"),
    ("distance batches that do not match", lambda: mjthread.distance(states, states[:1].repeat(3, 0)), "distance"),
    ("distance to a string", lambda: mjthread.distance(states, "abc"), "distance"),
    ("env of a billion moves", lambda: mjthread.ThreadEnv(backend, moves=10**9), "moves"),
    ("evaluator of a backend name", lambda: __import__("evolve.evaluate").evaluate.Evaluator("kinematic"), "backend"),
    ("forward logits a string", lambda: evolve.cnn_forward(kernels, observations, logits="yes"), "logits"),
    ("input maps of complex rasters", lambda: evolve.input_maps(observations[:, 0] + 0j, observations[:, 0]), "input_maps"),
    ("manipulation images beyond memory", lambda: backend.manipulation_images(states[0], 1, np.zeros(2), count=10**6), "count"),
    ("tasks unknown goals", lambda: mjthread.make_tasks(backend, 2, moves=1, rng=np.random.default_rng(0), goals="lines"), "goals"),
    ("score NaN states", lambda: mjthread.task_score(states * np.nan, states, states), "final"),
    ("score complex states", lambda: mjthread.task_score(states + 0j, states, states), "final"),
    ("score goal of another thread", lambda: mjthread.task_score(states, states, states[:, :5]), "goal"),
    ("score strings", lambda: mjthread.task_score("x", states, states), "final"),
    ("apply complex states", lambda: backend.apply(states + 1j, np.array([0, 0]), np.zeros((2, 2))), "states"),
    ("architecture float map counts", lambda: evolve.Architecture(((2.5, 2),), 5), "layers"),
    ("architecture even kernel", lambda: evolve.Architecture(((2, 2),), 4), "kernel_size"),
    ("architecture huge kernel", lambda: evolve.Architecture(((2, 2),), 100_001), "kernel_size"),
    ("architecture bool kernel", lambda: evolve.Architecture(((2, 2),), True), "kernel_size"),
    ("architecture layers not pairs", lambda: evolve.Architecture(((2, 2, 2),), 5), "layers"),
    ("cppn config infinite range", lambda: evolve.CPPNConfig(weight_range=float("inf")), "weight_range"),
    ("cppn config NaN grow", lambda: evolve.CPPNConfig(grow=float("nan")), "grow"),
    ("cppn config huge depth", lambda: evolve.CPPNConfig(max_depth=10**6), "max_depth"),
    ("cppn config float depth", lambda: evolve.CPPNConfig(max_depth=2.5), "max_depth"),
    ("policy config unknown stop", lambda: PolicyConfig(stop="sometimes"), "stop"),
    ("policy config stop_below above 1", lambda: PolicyConfig(stop_below=2.0), "stop_below"),
    ("policy name with a typo", lambda: evolve.load_policy("improved-one-step-s9x"), "--policy"),
    ("policy file missing", lambda: evolve.load_policy("gone/policy.json"), "policy file"),
    ("rasterize a thread of no nodes", lambda: mjthread.rasterize(np.zeros((0, 2))), "states"),
    ("policy evaluated on zero tasks", lambda: evolve.load_policy(SHELVED).evaluate(tasks=0), "tasks"),
    ("policy evaluated on a float of actions", lambda: evolve.load_policy(SHELVED).evaluate(actions=2.5), "actions"),
    ("input maps of NaN rasters", lambda: evolve.input_maps(observations[:, 0] * np.nan, observations[:, 0]), "input_maps: current"),
    ("decode a NaN mask", lambda: evolve.decode(np.zeros((2, 2, 48, 48)), states, pick_mask=np.full((2, 48, 48), np.nan)), "pick_mask"),
    ("cppn of a NaN scale", lambda: evolve.CPPN(ensemble.cppns[0].tree, (float("nan"), 1.0, 1.0, 1.0), (0.0,) * 4), "scale"),
    ("tasks whose goals do not match", lambda: mjthread.Tasks(tasks.start, tasks.goal[:1], tasks.nodes, tasks.targets), "goal"),
    ("tasks of NaN starts", lambda: mjthread.Tasks(np.full((2, 10, 2), np.nan), tasks.goal, tasks.nodes, tasks.targets), "start"),
    ("tasks subset of a string", lambda: tasks.subset("a"), "index"),
    ("tasks subset past the end", lambda: tasks.subset([5]), "index"),
    ("tasks subset of one position", lambda: tasks.subset(0), "index"),
    ("policy file short of scores", lambda: shelved(lambda d: d["scores"].update(policy=d["scores"]["policy"][:5])), "scores.policy"),
    ("policy file of negative tasks", lambda: shelved(lambda d: d["evaluation"].update(tasks=-3)), "evaluation.tasks"),
    ("policy file of a NaN baseline", lambda: shelved(lambda d: d["evaluation"]["heuristic"].update(mean=float("nan"))), "evaluation.heuristic.mean"),
    ("policy file of a share above 1", lambda: shelved(lambda d: d["evaluation"].update(no_manipulation=1.5)), "evaluation.no_manipulation"),
    ("policy file of a text curve", lambda: shelved(lambda d: d["provenance"]["curve"].update(best="x")), "provenance: curve"),
    ("train into a file name", lambda: Run(Path("r"), TrainConfig.from_dict(TINY)).train(out="log.txt"), "out"),
    ("tasks of starts outside the field", lambda: mjthread.Tasks(tasks.start * 10, tasks.goal, tasks.nodes, tasks.targets), "start"),
    ("score a task whose start is its goal", lambda: mjthread.task_score(states, states, states), "start and goal are identical"),
    ("cell size of resolution 0", lambda: mjthread.cell_size(0), "resolution"),
    ("cell size of a negative resolution", lambda: mjthread.cell_size(-1), "resolution"),
    ("cell size of a float resolution", lambda: mjthread.cell_size(2.5), "resolution"),
    ("cell size of a bool resolution", lambda: mjthread.cell_size(True), "resolution"),
    ("rasterize states outside the field", lambda: mjthread.rasterize(np.full((2, 10, 2), 5.0)), "states"),
    ("env step of a 2x2 action", lambda: (lambda e: (e.reset(), e.step(np.array([[1, 2], [3, 4]], dtype=np.uint8))))(mjthread.ThreadEnv(backend, seed=0)), "action"),
    ("config layers an integer", lambda: TrainConfig.from_dict({**TINY, "layers": 5}), "layers"),
    ("run folder with a NUL byte", lambda: Run.create("a\0b", TrainConfig.from_dict(TINY)), "run folder"),
    ("train on an executor name", lambda: Run(Path("r"), TrainConfig.from_dict(TINY)).train(out=None, executor="local"), "executor"),
    ("run of a threshold no task reaches", lambda: Run.create("r", TrainConfig.from_dict({**TINY, "threshold": 2.5})), "threshold"),
    ("policy file of an unknown backend", lambda: shelved(lambda d: d["evaluation"].update(backend="rope")), "evaluation.backend"),
    ("policy file of other backend options", lambda: shelved(lambda d: d["evaluation"].update(backend_options={"n_nodes": 16})), "evaluation.backend_options"),
    ("policy file of unknown goals", lambda: shelved(lambda d: d["evaluation"].update(goals="circles")), "evaluation.goals"),
    ("policy of a string ensemble", lambda: evolve.Policy("p", TrainConfig.from_dict(TINY), "not an ensemble", {}), "ensemble"),
    ("policy of an int name", lambda: evolve.Policy(3, TrainConfig.from_dict(TINY), ensemble, {}), "name"),
    ("policy of a dict config", lambda: evolve.Policy("p", {"backend": "kinematic"}, ensemble, {}), "config"),
    ("ensemble of ints", lambda: evolve.Ensemble(tuple(range(8)), ensemble.architecture), "cppns"),
    ("ensemble of a string architecture", lambda: evolve.Ensemble(ensemble.cppns, "big"), "architecture"),
    ("cppn of a string tree", lambda: evolve.CPPN("x", (1.0,) * 4, (0.0,) * 4), "tree"),
    ("forward on device None", lambda: evolve.cnn_forward(kernels, observations, device=None), "device"),
    ("forward object kernels", lambda: evolve.cnn_forward([np.zeros((1, 2, 2, 5, 5), dtype=object), kernels[1]], observations), "kernels"),
    ("decode NaN states", lambda: evolve.decode(np.zeros((2, 2, 8, 8)), np.full((2, 10, 2), np.nan)), "states"),
    ("decode complex maps", lambda: evolve.decode(np.zeros((2, 2, 8, 8)) + 1j, states), "maps"),
    ("tasks physics of another thread", lambda: mjthread.make_tasks(backend, 2, moves=1, rng=np.random.default_rng(0),
                                                                     physics=mjthread.make_backend("kinematic", n_nodes=12)), "physics"),
    ("backend options of an unknown one", lambda: mjthread.backends.check_options("kinematic", {"bogus": 1}), "bogus"),
    ("video at a rate near zero", lambda: __import__("mjthread.video").video.write_video("v.gif", [np.zeros((8, 8, 3), np.uint8)], fps=1e-9), "fps"),
    ("cppn of an extra key", lambda: evolve.CPPN.from_dict({**json.loads(ensemble.to_json())["cppns"][0], "extra": 1}), "cppn: unexpected key 'extra'"),
    ("ensemble architecture of an extra key", lambda: (lambda d: evolve.Ensemble.from_dict({**d, "architecture": {**d["architecture"], "extra": 1}}))(
        json.loads(ensemble.to_json())), "architecture: unexpected key 'extra'"),
    ("kernels of an even size", lambda: ensemble.kernels(size=4), "size must be odd"),
    ("kernels of an even numpy size", lambda: ensemble.kernels(size=np.int64(4)), "size must be odd"),
    ("kernels of size 0", lambda: ensemble.kernels(size=0), "size"),
    ("policy evaluated on empty goals", lambda: shelved(lambda d: None).evaluate(goals=""), "goals must be one of"),
    ("policy file of random goals and no actions", lambda: shelved(lambda d: d["evaluation"].update(goals="random")), "evaluation.actions"),
    ("shelve a name too long", lambda: evolve.shelf.write(dataclasses.replace(shelved(lambda d: None), name="a" * 101), "shelf"), "name 'aaa"),
    ("act on an empty raster", lambda: shelved(lambda d: None).act(np.zeros((48, 48)), np.eye(48)), "current shows no thread"),
    ("act on rasters of 255", lambda: shelved(lambda d: None).act((np.eye(48) * 255).astype(np.uint8), np.eye(48)), "0 and 1"),
    ("act on a non-square raster", lambda: shelved(lambda d: None).act(np.ones((48, 47)), np.eye(48)), "square"),
    ("act on a batch of another size", lambda: shelved(lambda d: None).act(np.ones((2, 48, 48)), np.ones((3, 48, 48))), "shaped like the goal"),
    ("act on a backend that is not one", lambda: shelved(lambda d: None).act(np.eye(48), np.eye(48), backend=3), "backend"),
    ("episode of a goal of strings", lambda: shelved(lambda d: None).episode(np.full((48, 48), "x")), "goal"),
    ("thread from a number", lambda: mjthread.thread_from(3, backend), "spec"),
    ("thread from an unknown shape", lambda: mjthread.thread_from("shape:heart", backend), "unknown shape"),
    ("thread from a backend name", lambda: mjthread.thread_from("random", "kinematic"), "backend"),
    ("thread from an int rng", lambda: mjthread.thread_from("random", backend, rng=3), "rng"),
    ("read a missing image", lambda: mjthread.read_image("gone.png"), "gone.png"),
    ("read an image at resolution 0", lambda: mjthread.read_image("gone.png", resolution=0), "resolution"),
    ("read an image of an unknown side", lambda: mjthread.read_image("gone.png", thread="grey"), "thread"),
    ("write a raster of 2s", lambda: mjthread.write_image("x.png", np.full((4, 4), 2)), "raster"),
    ("env of tasks that are not Tasks", lambda: mjthread.ThreadEnv(backend, tasks=3), "tasks"),
    ("env of tasks of another thread", lambda: mjthread.ThreadEnv(mjthread.make_backend("kinematic", n_nodes=12), tasks=tasks), "nodes"),
    ("env of zero actions", lambda: mjthread.ThreadEnv(backend, actions=0), "actions"),
    ("env of unknown goals", lambda: mjthread.ThreadEnv(backend, goals="lines"), "goals"),
    ("tasks of no shapes", lambda: mjthread.make_tasks(backend, 2, moves=1, rng=np.random.default_rng(0), goals="shapes", shapes=()), "shapes"),
    ("tasks of a shape twice", lambda: mjthread.make_tasks(backend, 2, moves=1, rng=np.random.default_rng(0), goals="shapes",
                                                           shapes=("u", "u")), "shapes"),
    ("trace NaN rasters", lambda: trace(np.full((2, 12, 12), np.nan), 10), "rasters"),
    ("trace a line of 2.5 points", lambda: trace(np.eye(12)[None], 2.5), "n must be an integer"),
    ("trace a line of -1 points", lambda: trace(np.eye(12)[None], -1), "n must be an integer"),
    ("trace rasters that are not square", lambda: trace(np.zeros((2, 12, 10)), 10), "square"),
    ("Trace of an empty raster", lambda: Trace(np.zeros((12, 12))), "no thread cells"),
    ("Trace of a list of text", lambda: Trace([["a"]]), "raster"),
    ("Trace at a NaN point", lambda: Trace(np.eye(12)).at(np.array([np.nan, 0.0])), "point"),
    ("Trace at a point off the thread", lambda: Trace(np.eye(12)).at(mjthread.geometry.cell_to_point(0, 11, 12)), "not on the traced thread"),
    ("Trace line of one point", lambda: Trace(np.eye(12)).line(1), "nodes"),
    ("counterparts of NaN fractions", lambda: counterparts(np.full((2, 12, 12), np.nan), np.zeros((2, 10, 2))), "fractions"),
    ("counterparts of goal lines that are not lines", lambda: counterparts(np.zeros((2, 12, 12)), np.zeros((2, 10))), "goal_lines"),
    ("thread model of an unknown kind", lambda: thread_model(backend, "bogus"), "model"),
    ("thread model of a backend name", lambda: thread_model("kinematic"), "backend"),
    ("checked move of -1 checks", lambda: checked_move(lambda s: np.zeros((1, 1, 12, 12)), np.eye(12)[None], np.zeros((1, 10, 2)),
                                                        backend, -1, 1), "checks"),
    ("checked move of a NaN margin", lambda: checked_move(lambda s: np.zeros((1, 1, 12, 12)), np.eye(12)[None], np.zeros((1, 10, 2)),
                                                           backend, 2, 1, margin=float("nan")), "margin"),
    ("checked move on a model that is not one", lambda: checked_move(lambda s: np.zeros((1, 1, 12, 12)), np.eye(12)[None],
                                                                      np.zeros((1, 10, 2)), "kinematic", 2, 1), "model"),
    ("cnn_forward of huge kernels", lambda: cnn_forward([np.full((1, 2, 2, 3, 3), 1e38)] * 2, np.ones((2, 2, 12, 12))), "overflowed"),
    ("cnn_forward of huge observations", lambda: cnn_forward(kernels, np.full((2, 2, 12, 12), 1e38)), "overflowed"),
    ("decode maps of no cells", lambda: decode(np.zeros((1, 2, 0, 0)), np.zeros((1, 10, 2))), "maps"),
    ("preset named by a list", lambda: evolve.preset(["paper-one-step"]), "unknown preset"),
    ("Run of a dict", lambda: Run("x", {"backend": "kinematic"}), "TrainConfig"),
]


def test_a_finished_run_does_not_train_again(tmp_path, finished):
    shutil.copytree(finished, tmp_path / "run")
    before = snapshot(tmp_path)
    with pytest.raises(ValueError, match="has finished") as info:
        Run.open(tmp_path / "run").train(out=None)
    assert "\n" not in str(info.value) and snapshot(tmp_path) == before


def test_a_shelf_file_named_otherwise_is_refused(tmp_path, monkeypatch, capsys):
    (tmp_path / "shelf").mkdir()
    shutil.copy(SHELVED, tmp_path / "shelf" / "other.json")
    monkeypatch.setenv("EVOLVE_SHELF", str(tmp_path / "shelf"))
    assert evolve_main(["policies"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "other.json" in lines[0] and "improved-one-step-s0.json" in lines[0], lines
    with pytest.raises(ValueError, match="other.json"):
        evolve.shelf.policies()


@pytest.mark.parametrize("name, call, match", [pytest.param(*row, id=row[0], marks=[NO_CUDA] if "CUDA" in row[2] else [])
                                               for row in API])
def test_bad_api_input(tmp_path, monkeypatch, name, call, match):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match=match) as info:
        call()
    assert "\n" not in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_numpy_scalars_are_good_input():
    config = TrainConfig.from_dict({**TINY, "population": np.int64(4), "threshold": np.float64(0.2), "seed": np.uint8(3)})
    assert (config.population, config.seed) == (4, 3) and type(config.population) is int
    assert json.loads(json.dumps(config.to_dict()))["threshold"] == 0.2
    assert len(mjthread.make_tasks(backend, np.int32(3), moves=np.int64(1), rng=np.random.default_rng(0))) == 3
    assert evolve.Architecture(((np.int64(2), 2),), np.int16(5)).kernel_size == 5
    assert mjthread.make_backend("kinematic", n_nodes=np.int64(12)).n_nodes == 12
    assert len(mjthread.make_tasks(backend, 2, moves=1, rng=np.random.default_rng(0), threshold=np.float32(0.1))) == 2
    assert mjthread.cell_size(np.int64(48)) == mjthread.cell_size(48)


def test_numpy_scalars_in_nested_settings_make_a_run(tmp_path):
    settings = {**TINY, "mutation_rate": np.float32(0.25), "backend_options": {"n_nodes": np.int64(10)},
                "cppn": {"max_depth": np.int64(2)}, "policy": {"stop_below": np.float64(0.1)}}
    run = Run.create(tmp_path / "run", TrainConfig.from_dict(settings))
    assert json.loads((run.folder / "config.json").read_text())["backend_options"] == {"n_nodes": 10}
