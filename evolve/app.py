"""`evolve app`: a local page (Gradio) to try a shelf policy on your own start and goal.

Choose a policy, the backend, the start (random, a shape or an uploaded file) and the goal (drawn on
the canvas, a shape or an uploaded picture), then Solve: the page plays the episode (`evolve.page.play`)
and shows its video, each action's pick and place beside the CNN's maps, the score after each action and
the final score beside the iterated heuristic's. It binds to 127.0.0.1 unless told otherwise and offers
no public share link. Needs the extra: `pip install 'mjthread[app]'`.
"""

from __future__ import annotations

import collections
import os
import shutil
import tempfile
from pathlib import Path

from evolve import page
from mjthread.models import PREDICTORS
from mjthread.render import grid
from mjthread.shapes import SHAPES

CANVAS = 400
"""Side of the drawing canvas, pixels (it spans the table)."""
FILES = [".png", ".jpg", ".jpeg", ".json", ".npy"]
"""What the page's uploads take."""
KEEP = 8
"""Episode folders (video, plot, drawings) the page keeps on disk; older ones are removed."""
CONCURRENT = 2
"""Episodes solved at once (each browser tab gets its own results; more wait in Gradio's queue)."""


def build():
    """The page as a gradio.Blocks."""
    os.environ.setdefault("GRADIO_ANALYTICS_ENABLED", "False")
    import gradio as gr

    choices, recent = page.policy_choices(), collections.deque()
    with gr.Blocks(title="evolve: draw a goal, watch a policy reach it") as demo:
        gr.Markdown("## Draw a goal, watch a shelf policy reach it\nA thread lies on the table; the policy sees it and "
                    "your goal as two 48x48 rasters and picks up one point and puts it down, action after action.")
        with gr.Row():
            with gr.Column():
                policy = gr.Dropdown(choices, value=page.DEFAULT_POLICY, label="policy (kind, training backend, recorded score)",
                                     elem_id="policy")
                backend = gr.Radio(["kinematic", "mujoco"], value="kinematic", label="backend (mujoco: the MuJoCo cable)",
                                   elem_id="backend")
                model = gr.Dropdown([("the policy's own", None), *[(m, m) for m in PREDICTORS]], value=None, elem_id="model",
                                    label="a traced policy's checks predict with (cable: the model fitted to the MuJoCo cable)")
                actions = gr.Slider(1, page.MAX_ACTIONS, value=10, step=1, label="most actions", elem_id="actions")
                start_source = gr.Radio(list(page.STARTS), value="random", label="start", elem_id="start-source")
                with gr.Row():
                    seed = gr.Number(0, precision=0, minimum=0, label="seed (random starts, shape poses)", elem_id="seed")
                    start_shape = gr.Dropdown(list(SHAPES), value="line", label="start shape", elem_id="start-shape")
                with gr.Accordion("start file", open=False):
                    start_file = gr.File(label="start file (.png, .jpg, .json, .npy; at most 5 MB)", file_types=FILES, height=120)
            with gr.Column():
                goal_source = gr.Radio(list(page.GOALS), value="drawing", label="goal", elem_id="goal-source")
                drawing = gr.Sketchpad(label="draw the goal thread as one stroke", type="numpy", image_mode="RGBA",
                                       canvas_size=(CANVAS, CANVAS), fixed_canvas=True, layers=False, transforms=(),
                                       brush=gr.Brush(default_size=8, colors=["#000000"], color_mode="fixed"), elem_id="canvas")
                goal_shape = gr.Dropdown(list(SHAPES), value="u", label="goal shape", elem_id="goal-shape")
                with gr.Accordion("goal file", open=False):
                    goal_file = gr.File(label="goal picture or state (.png, .jpg, .json, .npy; at most 5 MB)", file_types=FILES, height=120)
        solve = gr.Button("Solve", variant="primary", elem_id="solve")
        summary = gr.Markdown(elem_id="summary")
        with gr.Row():
            video = gr.Video(label="the episode", autoplay=True, elem_id="video")
            plot = gr.Image(label="score after each action", elem_id="plot")
        panels = gr.Image(label="each action: pick (small ring) and place (large ring) on the thread, then the CNN's pick and place maps",
                          elem_id="panels")

        solve.click(_solver(gr, recent), [policy, backend, model, actions, start_source, seed, start_shape, start_file,
                          goal_source, drawing, goal_shape, goal_file], [summary, video, plot, panels])
    return demo.queue(default_concurrency_limit=CONCURRENT)


def _solver(gr, recent: collections.deque):
    """The Solve button's handler: the page's inputs -> summary, video, plot and panels of one episode, played
    in a folder of its own (`recent` keeps the last KEEP)."""
    def run(policy_name, backend_name, checks_model, steps, start_kind, seed_value, start_name, start_upload,
            goal_kind, canvas, goal_name, goal_upload, progress=gr.Progress()):
        start = {"source": start_kind, "seed": seed_value, "shape": start_name, "file": start_upload}
        goal = {"source": goal_kind, "seed": seed_value, "shape": goal_name, "file": goal_upload, "drawing": canvas}
        folder = Path(tempfile.mkdtemp(prefix="evolve-page-"))
        recent.append(folder)
        while len(recent) > KEEP:  # Gradio has copied the older episodes' files into its own cache
            shutil.rmtree(recent.popleft(), ignore_errors=True)
        try:
            played = page.play(policy_name, backend_name, start, goal, steps, model=checks_model, folder=folder,
                               progress=lambda fraction, text: progress(fraction, desc=text))
        except page.PageError as exc:
            raise gr.Error(str(exc), print_exception=False) from None
        return played.summary, str(played.video), str(played.plot), grid(played.panels, columns=min(2, len(played.panels))) if played.panels else None

    return run


def serve(host: str = "127.0.0.1", port: int = 7860) -> None:
    """Serve the page on host:port until interrupted (no share link)."""
    build().launch(server_name=host, server_port=port, share=False, max_file_size=page.MAX_UPLOAD_BYTES,
                   inbrowser=False, show_error=True)
