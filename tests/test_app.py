"""The page (`evolve app`): its handlers as library functions, then the page itself driven in a real browser."""

import math
import os

import numpy as np
import pytest

from bench.bench_app import CHROMIUM, browser, draw, final_score, serving
from evolve import page, shelf
from evolve.solve import solve
from mjthread import make_backend
from mjthread.files import write_image
from mjthread.specs import thread_from


def canvas(*strokes, side: int = 400) -> dict:
    """The Sketchpad's value: a transparent RGBA canvas with black strokes, each [(x, y), ...] in pixels."""
    image = np.zeros((side, side, 4), np.uint8)
    yy, xx = np.mgrid[0:side, 0:side]
    for stroke in strokes:
        for (x0, y0), (x1, y1) in zip(stroke, stroke[1:]):
            for t in np.linspace(0, 1, 40):
                image[np.hypot(xx - (x0 + t * (x1 - x0)), yy - (y0 + t * (y1 - y0))) < 5] = (0, 0, 0, 255)
    return {"background": None, "layers": [], "composite": image}


WAVE = [(110 + 10 * k, 200 + 30 * math.sin(k / 3)) for k in range(21)]
"""A drawn stroke about as long as the thread."""


def test_every_shelf_policy_is_offered_with_its_kind_backend_and_score():
    choices = dict((name, label) for label, name in page.policy_choices())
    assert set(choices) == {p.name for p in shelf.policies()} and page.DEFAULT_POLICY in choices
    label = choices["closed-loop-traced-shift-k16-s0"]
    assert "traced, 16 checks" in label and "kinematic" in label and f"{shelf.load('closed-loop-traced-shift-k16-s0').evaluation['policy']['mean']:.3f}" in label


def test_threads_from_each_source_are_those_of_the_library(tmp_path):
    backend = make_backend("kinematic")
    rng = lambda: np.random.default_rng(4)
    assert np.array_equal(page.thread("random", backend, seed=4), thread_from("random", backend, rng=rng()))
    assert np.array_equal(page.thread("shape", backend, seed=4, shape="u"), thread_from("shape:u", backend, rng=rng()))
    state = thread_from("shape:s", backend, rng=rng())
    np.save(tmp_path / "s.npy", state)
    assert np.array_equal(page.thread("file", backend, file=str(tmp_path / "s.npy")), state)
    drawn = page.thread("drawing", backend, drawing=canvas(WAVE), which="goal", folder=tmp_path)
    assert drawn.shape == state.shape and (tmp_path / "goal-drawing.png").is_file()


@pytest.mark.parametrize("source, keywords, match", [
    ("drawing", {"drawing": None}, "draw the thread on the canvas first"),
    ("drawing", {"drawing": canvas()}, "the canvas is empty"),
    ("drawing", {"drawing": canvas([(50, 100), (100, 100)], [(250, 300), (300, 300)])}, "goal"),
    ("drawing", {"drawing": canvas([(20, 200), (380, 200), (380, 20), (20, 20)])}, "longer"),
    ("drawing", {"drawing": canvas([(190, 200), (220, 200)])}, "shorter"),
    ("shape", {"shape": "heart"}, "choose a shape"),
    ("file", {"file": None}, "upload a picture"),
    ("random", {"seed": -1}, "seed"),
    ("random", {"seed": 1.5}, "seed"),
    ("sky", {}, "unknown source"),
])
def test_what_cannot_be_a_thread_is_one_message_naming_the_input(tmp_path, source, keywords, match):
    with pytest.raises(page.PageError, match=match) as info:
        page.thread(source, make_backend("kinematic"), which="goal", folder=tmp_path, **keywords)
    assert "\n" not in str(info.value) and str(tmp_path) not in str(info.value)


def test_uploads_over_5_mb_or_4096_px_are_refused(tmp_path):
    big = tmp_path / "big.png"
    big.write_bytes(b"\0" * (page.MAX_UPLOAD_BYTES + 1))
    with pytest.raises(page.PageError, match="over the page's limit of 5 MB"):
        page.thread("file", make_backend("kinematic"), file=str(big), which="goal")
    wide = tmp_path / "wide.png"
    write_image(wide, np.full((8, 4097, 3), 255, np.uint8))
    with pytest.raises(page.PageError, match="4096"):
        page.thread("file", make_backend("kinematic"), file=str(wide), which="goal")


def test_an_episode_on_the_page_is_the_library_s_episode(tmp_path):
    start, goal = {"source": "random", "seed": 2}, {"source": "shape", "shape": "u", "seed": 2}
    heard = []
    played = page.play(page.DEFAULT_POLICY, "kinematic", start, goal, 6, folder=tmp_path,
                       progress=lambda fraction, text: heard.append(fraction))
    policy, backend = shelf.load(page.DEFAULT_POLICY), make_backend("kinematic")
    alone = solve(policy, backend, page.thread(backend=backend, **start), page.thread(backend=backend, **goal), actions=6)
    assert np.array_equal(played.solution.scores, alone.scores) and played.solution.heuristic == alone.heuristic
    assert f"{alone.final:.3f}" in played.summary and f"{alone.heuristic:.3f}" in played.summary
    assert len(played.panels) == len(alone.actions) and played.video.stat().st_size > 0 and played.plot.stat().st_size > 0
    assert heard == sorted(heard) and len(heard) == len(alone.actions) + 2 and heard[-1] < 1


@pytest.mark.parametrize("arguments, match", [
    (("nope", "kinematic", 10), "policy"), ((page.DEFAULT_POLICY, "rope", 10), "backend"),
    ((page.DEFAULT_POLICY, "kinematic", 0), "actions"), ((page.DEFAULT_POLICY, "kinematic", 31), "actions"),
    ((page.DEFAULT_POLICY, "kinematic", 10, "bogus"), "checks"),
])
def test_bad_page_choices_are_one_message(arguments, match):
    name, backend, actions, *model = arguments
    with pytest.raises(page.PageError, match=match):
        page.play(name, backend, {"source": "random"}, {"source": "shape", "shape": "u"}, actions, model=(model or [None])[0])


def test_the_same_start_and_goal_is_refused():
    with pytest.raises(page.PageError, match="nothing to solve"):
        page.play(page.DEFAULT_POLICY, "kinematic", {"source": "random", "seed": 1}, {"source": "random", "seed": 1}, 4)


# ---- the page in a real browser ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def served():
    """`evolve app` on a free port, as a user starts it: its URL."""
    if not CHROMIUM.is_file():
        pytest.fail(f"the browser test needs Chromium at {CHROMIUM}: apt-get install -y chromium (make test does it as root)")
    with serving() as url:
        yield url


def test_the_page_in_a_browser(served, tmp_path):
    """Draw a goal with the mouse, solve it, and a second tab solving at the same time gets its own episode."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        chromium = browser(p)
        try:
            tab = chromium.new_page(viewport={"width": 1280, "height": 1400})
            tab.goto(served)
            tab.wait_for_selector("#solve")
            tab.click("#solve")  # nothing drawn yet: a message, and the page goes on serving
            tab.get_by_text("draw the thread on the canvas first").first.wait_for(timeout=30_000)
            draw(tab)
            tab.locator("#policy input").fill(page.DEFAULT_POLICY)
            tab.keyboard.press("Enter")
            other = chromium.new_page(viewport={"width": 1280, "height": 1400})
            other.goto(served)
            other.wait_for_selector("#solve")
            other.locator("#goal-source").get_by_text("shape", exact=True).click()
            tab.click("#solve")
            other.click("#solve")
            score, theirs = final_score(tab, 120_000), final_score(other, 120_000)
            assert 0 <= score < 1
            alone = page.play(page.DEFAULT_POLICY, "kinematic", {"source": "random", "seed": 0},
                              {"source": "shape", "shape": "u", "seed": 0}, 10, folder=tmp_path)
            assert f"{theirs:.3f}" == f"{alone.solution.final:.3f}"
            tab.wait_for_function("(document.querySelector('#video video') || {readyState: 0}).readyState >= 2", timeout=60_000)
            tab.screenshot(path=str(tmp_path / "app.png"), full_page=True)
            if os.environ.get("APP_SCREENSHOT"):  # make app-screenshot: the README's picture
                tab.screenshot(path=os.environ["APP_SCREENSHOT"], full_page=True)
        finally:
            chromium.close()


def test_the_page_without_gradio_says_how_to_get_it(monkeypatch, capsys):
    import importlib.util

    from evolve.cli import main

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "gradio" else real(name, *a))
    assert main(["app", "--port", "7999"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "pip install 'mjthread[app]'" in lines[0]
