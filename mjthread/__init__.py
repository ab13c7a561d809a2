"""mjthread: a thread on a table, simulated by MuJoCo physics or the paper's kinematic model.

Public API (stable names): `make_backend`, `rasterize`, `distance`, `task_score`,
`make_tasks`, `Tasks`, `Backend`, `ThreadEnv`, and a user's own threads: `thread_from` (a spec:
random, a shape at a pose, a state file, a drawing), `read_image`, `write_image`.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # must precede any import of mujoco

from mjthread.backends import BACKENDS, Backend, make_backend  # noqa: E402
from mjthread.env import ThreadEnv  # noqa: E402
from mjthread.geometry import RESOLUTION, cell_size, distance, task_score  # noqa: E402
from mjthread.images import read_image, write_image  # noqa: E402
from mjthread.raster import rasterize  # noqa: E402
from mjthread.specs import thread_from  # noqa: E402
from mjthread.tasks import Tasks, make_tasks  # noqa: E402

__all__ = [
    "BACKENDS",
    "Backend",
    "RESOLUTION",
    "Tasks",
    "ThreadEnv",
    "cell_size",
    "distance",
    "make_backend",
    "make_tasks",
    "rasterize",
    "read_image",
    "task_score",
    "thread_from",
    "write_image",
]
