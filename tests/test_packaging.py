"""What a user installs is what the code needs: declared dependencies, package data, versions, imports."""

import ast
import importlib.resources
import os
import subprocess
import sys
import tomllib
from pathlib import Path

from evolve.cli import main

ROOT = Path(__file__).resolve().parents[1]
DISTRIBUTION = {"dm_env": "dm-env", "dm_control": "dm-control", "PIL": "pillow", "imageio_ffmpeg": "imageio-ffmpeg"}
"""Import name -> distribution name, where they differ."""


def third_party_imports(package: str) -> set[str]:
    names = set()
    for path in (ROOT / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n not in ("mjthread", "evolve", "__future__")}


def test_every_imported_module_is_a_declared_dependency():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    name = lambda d: d.split(">")[0].split("=")[0].split("<")[0].split("[")[0].strip().lower()
    declared = {name(d) for d in project["dependencies"] + project["optional-dependencies"]["ray"] + project["optional-dependencies"]["app"]}
    used = third_party_imports("mjthread") | third_party_imports("evolve")
    missing = {DISTRIBUTION.get(n, n).lower() for n in used} - declared
    assert used and not missing, missing


def test_the_scene_is_package_data():
    scene = importlib.resources.files("mjthread.assets") / "thread.xml"
    assert scene.is_file() and "<flexcomp" in scene.read_text()


def test_version_flag(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("evolve (mjthread) ")


def run_python(code: str, **env) -> str:
    environ = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    environ.update(env)
    done = subprocess.run([sys.executable, "-c", code], env=environ, capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_importing_mjthread_keeps_the_users_gl_choice():
    assert run_python("import os, mjthread, evolve; print(os.environ['MUJOCO_GL'])", MUJOCO_GL="osmesa") == "osmesa"


def test_the_kinematic_world_needs_no_mujoco_and_no_gl():
    code = ("import sys, numpy as np, mjthread, evolve.run\n"
            "b = mjthread.make_backend('kinematic', n_nodes=8)\n"
            "t = mjthread.make_tasks(b, 2, moves=1, rng=np.random.default_rng(0))\n"
            "b.render(t.start, size=16); b.observe(t.goal)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'OpenGL', 'dm_control')))")
    assert run_python(code) == "[]"


def test_the_shelf_is_package_data():
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "evolve.shelf" in tool["packages"] and tool["package-data"]["evolve.shelf"] == ["*.json"]
    shipped = [p.name for p in (importlib.resources.files("evolve.shelf")).iterdir() if p.name.endswith(".json")]
    assert shipped and sorted(shipped) == sorted(p.name for p in (ROOT / "evolve" / "shelf").glob("*.json"))


def test_the_command_line_help_needs_no_torch():
    assert run_python("import sys, evolve, evolve.cli\nevolve.cli.parser()\nprint('torch' in sys.modules)") == "False"


def test_a_reader_that_stops_early_ends_the_output_quietly():
    done = subprocess.run(f"{sys.executable} -m evolve policies --json | head -c 1", shell=True, capture_output=True,
                          text=True, timeout=120, cwd=ROOT)
    assert done.stdout == "[" and done.stderr == ""
