"""The lab: the studies and result scripts behind docs/results.md and docs/beyond.md.

It imports the library (`evolve`, `mjthread`) and is never imported by it. Run its commands
from a checkout: `python -m lab.study NAME`, `python -m lab.collect RUN ...`, and the others.
"""
