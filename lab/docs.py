"""Regenerate every results table in README.md and docs/*.md from results/*.json (`make docs`).

A generated table sits between two markers, which the page keeps:

    <!-- table: NAME -->
    | ... the table lab.report prints for NAME ... |
    <!-- /table -->

    python -m lab.docs            # rewrite the pages whose tables changed
    python -m lab.docs --check    # exit 1, naming them, if any page differs from what it would write
"""

from __future__ import annotations

import re
from pathlib import Path

from lab.cli import parser, run
from lab.report import table
from mjthread.files import write_text

ROOT = Path(__file__).resolve().parent.parent
BLOCK = re.compile(r"(<!-- table: (?P<name>[\w.-]+) -->\n)(?P<body>.*?)\n?<!-- /table -->", re.S)


def pages() -> list[Path]:
    """The pages that may hold generated tables."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def render(text: str) -> str:
    """`text` with every marked table printed anew."""
    return BLOCK.sub(lambda m: m.group(1) + table(m.group("name")) + "\n<!-- /table -->", text)


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.docs", __doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true", help="write nothing; exit 1 if a page would change")
    args = p.parse_args(argv)
    stale = []
    for page in pages():
        text = page.read_text()
        fresh = render(text)
        if fresh != text:
            stale.append(page.relative_to(ROOT))
            if not args.check:
                write_text(page, fresh)
    verb = "differ from their tables" if args.check else "rewritten"
    print(f"{', '.join(map(str, stale))}: {verb}" if stale else "every generated table is up to date")
    return 1 if stale and args.check else 0


if __name__ == "__main__":
    run(main, "python -m lab.docs")
