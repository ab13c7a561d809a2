"""The page (`evolve app`) in a real browser: its first load, a 10-action solve on each backend.

    .venv/bin/python bench/bench_app.py [--out results/bench-app.json]

Starts `evolve app` on a free port and opens it in Debian's Chromium with Playwright (drawing on the
canvas is left to the tests: here the page solves its default goal (shape u, random start of seed 0) on the
kinematic thread and on the MuJoCo cable (whose progress the page shows while it runs). The plain baseline,
measured in the same run: the same episode through the library (`evolve.page.play`, what the page's handler
calls), so the ratio is the page's own cost. Targets (issue "A page to try it"): first load <= 5 s, kinematic <= 10 s, cable <= 90 s. The helpers here
(`serving`, `draw`, `final_score`) also drive tests/test_app.py.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = Path("/usr/bin/chromium")
"""Debian's Chromium (Playwright's own browser download is not reachable here)."""
STROKE = [(0.3 + 0.02 * k, 0.5 + 0.08 * math.sin(k / 3)) for k in range(21)]
"""A goal stroke in [0, 1]^2 of the canvas, about as long as the thread."""


@contextlib.contextmanager
def serving(timeout: float = 120.0):
    """`evolve app` on a free port, as a user starts it; yields its URL and stops it after."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen([sys.executable, "-m", "evolve", "app", "--port", str(port)], cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.time() + timeout
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if server.poll() is not None or time.time() > deadline:
                    raise RuntimeError(f"evolve app did not start: {server.stdout.read() if server.poll() is not None else 'timed out'}")
                time.sleep(0.3)
        yield f"http://127.0.0.1:{port}/"
    finally:
        server.terminate()
        server.wait(timeout=30)


def browser(playwright):
    """Chromium, launched from the system's binary."""
    if not CHROMIUM.is_file():
        raise RuntimeError(f"the page's browser checks need Chromium at {CHROMIUM}: apt-get install -y chromium")
    return playwright.chromium.launch(executable_path=str(CHROMIUM), args=["--no-sandbox"])


def draw(tab, points=STROKE) -> None:
    """Select the draw tool and draw a stroke through `points` (x, y) in [0, 1]^2 of the canvas with the mouse."""
    tab.locator("#canvas button[aria-label='Brush']").first.click()
    box = tab.locator("#canvas canvas").first.bounding_box()
    side = min(box["width"], box["height"])
    x0, y0 = box["x"] + (box["width"] - side) / 2, box["y"] + (box["height"] - side) / 2
    tab.mouse.move(x0 + points[0][0] * side, y0 + points[0][1] * side)
    tab.mouse.down()
    for x, y in points[1:]:
        tab.mouse.move(x0 + x * side, y0 + y * side, steps=2)
    tab.mouse.up()


def final_score(tab, timeout_ms: int, expect: str = "") -> float:
    """The final score the page shows once it has finished an episode whose summary holds `expect`."""
    tab.wait_for_function("([expect]) => { const s = (document.querySelector('#summary') || {innerText: ''}).innerText;"
                          " return s.includes('Final score') && s.includes(expect) && !s.includes('processing'); }",
                          arg=[expect], timeout=timeout_ms)
    return float(tab.locator("#summary").inner_text().split("Final score")[1].split()[0])


def solve_on_page(tab, backend: str, timeout_ms: int) -> tuple[float, float, bool]:
    """Seconds from Solve to the score shown, the score, and whether progress was shown meanwhile."""
    tab.locator("#backend").get_by_text(backend, exact=True).click()
    began = time.perf_counter()
    tab.click("#solve")
    progress = False
    with contextlib.suppress(Exception):
        tab.locator(".progress-text, .eta-bar, .progress-level").first.wait_for(timeout=5_000)
        progress = True
    score = final_score(tab, timeout_ms, f"on the {backend} thread")
    return time.perf_counter() - began, score, progress


def main() -> None:
    from playwright.sync_api import sync_playwright

    from evolve import page
    from mjthread.files import write_json
    from mjthread.provenance import cpu_model

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "results" / "bench-app.json")
    args = p.parse_args()
    if not CHROMIUM.is_file():
        sys.exit(f"bench_app.py: error: the page's benchmark needs Chromium at {CHROMIUM}: apt-get install -y chromium")
    rows = {}
    with serving() as url, sync_playwright() as pw:
        chromium = browser(pw)
        tab = chromium.new_page(viewport={"width": 1280, "height": 1400})
        began = time.perf_counter()
        tab.goto(url)
        tab.wait_for_selector("#canvas canvas")
        load = time.perf_counter() - began
        tab.locator("#goal-source").get_by_text("shape", exact=True).click()  # the page's default: shape u, seed 0
        for backend, limit in (("kinematic", 10.0), ("mujoco", 90.0)):
            seconds, score, progress = solve_on_page(tab, backend, 600_000)
            rows[backend] = {"page_seconds": round(seconds, 2), "score": score, "progress_shown": progress, "target_seconds": limit}
        chromium.close()
    for backend in rows:  # the baseline: the same episode through the library, no page or browser
        began = time.perf_counter()
        page.play(page.DEFAULT_POLICY, backend, {"source": "random", "seed": 0}, {"source": "shape", "shape": "u", "seed": 0}, 10)
        rows[backend]["library_seconds"] = round(time.perf_counter() - began, 2)
        rows[backend]["ratio"] = round(rows[backend]["page_seconds"] / rows[backend]["library_seconds"], 2)
    result = {"command": "python bench/bench_app.py", "cpu": cpu_model(), "policy": page.DEFAULT_POLICY, "actions": 10,
              "first_load_seconds": round(load, 2), "first_load_target_seconds": 5.0, "solves": rows}
    write_json(args.out, result)
    print(f"first load {load:.2f} s (target 5)")
    for backend, row in rows.items():
        print(f"{backend:9s} 10 actions on the page {row['page_seconds']:.2f} s (target {row['target_seconds']:g}), "
              f"through the library {row['library_seconds']:.2f} s, ratio {row['ratio']:.2f}; progress shown: {row['progress_shown']}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
