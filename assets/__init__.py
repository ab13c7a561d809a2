"""The MuJoCo scene files, installed as the package data `mjthread.assets` (read with importlib.resources)."""
