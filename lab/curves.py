"""The learning curves of the direct and the CPPN encoding, side by side (docs/beyond/direct-curves.png).

    .venv/bin/python -m lab.curves

Best and median fitness of every generation (the generation's own tasks, which both GAs
share for the same seed), mean over the 3 seeds, from results/paper-one-step-s*.json and
results/direct-paper-one-step-s*.json.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lab.cli import parser, run  # noqa: E402

HERE = Path(__file__).resolve().parent.parent / "results"
"""The results folder."""
OUT = HERE.parent / "docs" / "beyond" / "direct-curves.png"


def curves(prefix: str) -> dict[str, np.ndarray]:
    runs = [json.loads(f.read_text()) for f in sorted(HERE.glob(f"{prefix}-s*.json"))]
    length = min(len(r["curve"]["best"]) for r in runs)
    return {k: np.mean([r["curve"][k][:length] for r in runs], axis=0) for k in ("best", "median")}


def main(argv: list[str] | None = None) -> int:
    parser("python -m lab.curves", __doc__.split("\n\n")[0]).parse_args(argv)
    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=120)
    for label, prefix, color in (("CPPN ensembles", "paper-one-step", "tab:blue"), ("direct kernels", "direct-paper-one-step", "tab:orange")):
        c = curves(prefix)
        g = np.arange(1, len(c["best"]) + 1)
        ax.plot(g, c["best"], color=color, label=f"{label}: best")
        ax.plot(g, c["median"], color=color, linestyle="--", label=f"{label}: median")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness (mean task score, lower is better)")
    ax.set_title("paper-one-step settings, 3 seeds, the same tasks per generation")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(OUT)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.curves")
