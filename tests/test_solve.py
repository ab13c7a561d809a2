"""`evolve solve`: one episode from a user's start to a user's goal, its video, record and replay."""

import json

import numpy as np

import evolve
from evolve.cli import main
from evolve.solve import _digest, solve
from mjthread import make_backend, thread_from
from mjthread.shapes import named_shape
from mjthread.video import video_info
from tests.test_specs import write_drawing

ACCEPTANCE = ["solve", "--policy", "closed-loop-traced-shift-k16-s0", "--start", "random", "--goal", "shape:u",
              "--actions", "10", "--seed", "3"]


def run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_the_acceptance_episode_ends_nearer_its_goal(capsys):
    code, out, err = run(capsys, ACCEPTANCE + ["--json"])
    episode = json.loads(out)
    assert code == 0 and err == ""
    assert episode["score"] == "order-free" and 1 <= len(episode["actions"]) <= 10
    assert episode["final"] == episode["actions"][-1]["score"] < 1.0  # the start scores 1 by definition
    assert set(episode["actions"][0]) >= {"pick", "place", "score"}


def test_the_command_plays_what_the_library_plays(capsys):
    episode = json.loads(run(capsys, ACCEPTANCE + ["--json"])[1])
    policy = evolve.load_policy("closed-loop-traced-shift-k16-s0")
    backend = policy.backend()
    rng = np.random.default_rng(3)
    start, goal = thread_from("random", backend, rng=rng), thread_from("shape:u", backend, rng=rng)
    solution = solve(policy, backend, start, goal, actions=10)
    assert [a["score"] for a in episode["actions"]] == solution.scores.tolist()
    assert episode["heuristic"] == solution.heuristic


def test_a_record_replays_bit_identically_and_an_edited_one_is_refused(tmp_path, capsys):
    record = tmp_path / "episode.json"
    code, out, _ = run(capsys, ACCEPTANCE + ["--record", str(record), "--out", str(tmp_path / "e.gif")])
    assert code == 0 and video_info(tmp_path / "e.gif")[0] > 20
    code, again, err = run(capsys, ["solve", "--replay", str(record)])
    assert code == 0 and "bit-identically" in again and again.splitlines()[:-1] == out.splitlines()[:-2]
    data = json.loads(record.read_text())
    data["steps"][0]["score"] = 0.0
    (tmp_path / "edited.json").write_text(json.dumps(data))
    code, _, err = run(capsys, ["solve", "--replay", str(tmp_path / "edited.json")])
    assert code == 2 and "edited by hand" in err
    data = json.loads(record.read_text())
    data["commit"] = "0" * 40
    data["digest"] = _digest({k: v for k, v in data.items() if k != "digest"})
    (tmp_path / "old.json").write_text(json.dumps(data))
    code, _, err = run(capsys, ["solve", "--replay", str(tmp_path / "old.json")])
    assert code == 2 and "recorded at commit 0000" in err
    data = json.loads(record.read_text())
    data["steps"][1]["state"][0][0] += 1e-12  # a number the replay does not reproduce, sealed anew
    data["digest"] = _digest({k: v for k, v in data.items() if k != "digest"})
    (tmp_path / "other.json").write_text(json.dumps(data))
    code, _, err = run(capsys, ["solve", "--replay", str(tmp_path / "other.json")])
    assert code == 2 and "action 2 differs" in err


def test_an_episode_played_with_changed_checks_replays_with_them(tmp_path, capsys):
    record = tmp_path / "episode.json"
    changed = ["--margin", "0.1", "--verify", "3"]
    code, out, _ = run(capsys, ACCEPTANCE[:-4] + ["--actions", "3", "--seed", "3", *changed, "--record", str(record)])
    assert code == 0 and json.loads(record.read_text())["policy_checks"] == {"margin": 0.1, "verify": 3}
    code, again, err = run(capsys, ["solve", "--replay", str(record)])
    assert code == 0 and "bit-identically" in again, err
    plain = json.loads(run(capsys, ACCEPTANCE[:-4] + ["--actions", "3", "--seed", "3", "--json"])[1])
    assert plain["actions"] != json.loads(run(capsys, ACCEPTANCE[:-4] + ["--actions", "3", "--seed", "3", *changed, "--json"])[1])["actions"]


def test_an_episode_that_tracks_the_thread_replays_bit_identically(tmp_path, capsys):
    record = tmp_path / "episode.json"
    tracked = ["--track", "--smooth", "1", "--lookahead", "2"]
    code, out, _ = run(capsys, ACCEPTANCE[:-4] + ["--actions", "3", "--seed", "3", *tracked, "--record", str(record)])
    assert code == 0 and json.loads(record.read_text())["policy_checks"] == {"track": True, "smooth": 1, "lookahead": 2}
    code, again, err = run(capsys, ["solve", "--replay", str(record)])
    assert code == 0 and "bit-identically" in again, err


def test_a_drawn_goal_is_reached_and_the_output_says_how_it_was_scored(tmp_path, capsys):
    backend = make_backend("kinematic")
    drawn = named_shape("s", 32, backend.spacing, backend.angle_limit, pose=(0.1, -0.1, 30.0))
    path = write_drawing(tmp_path / "goal.png", drawn + np.sin(np.arange(32) / 3)[:, None] * 0.01, size=1500, width=20)
    code, out, _ = run(capsys, ["solve", "--policy", "closed-loop-traced-shift-k16-s0", "--start", "random",
                                "--goal", path, "--seed", "1"])
    assert code == 0 and "traced: fit error" in out and "order-free" in out
    assert float(out.splitlines()[-1].split()[2]) <= 0.35


def test_a_policy_that_stops_ends_the_episode(capsys):
    goal = "shape:arc@0,0,0"
    episode = json.loads(run(capsys, ["solve", "--policy", "closed-loop-one-step-warm-s0", "--start", "shape:arc@0.05,0,0",
                                      "--goal", goal, "--json"])[1])
    assert episode["stopped"] and len(episode["actions"]) < 10
