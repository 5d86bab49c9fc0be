"""A non-editable install works away from the repository: the wheel holds the packages and the shipped
assets, its console scripts run, ``python -m dashboard`` runs, and the attention NOP loads its weights."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow

COPY_IGNORED = (".git", ".venv", "build", "dist", "runs", "results", "*.egg-info", "__pycache__", ".*cache")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, dict[str, str]]:
    """The project's wheel, built and installed (no dependencies: the test's environment has them) into a
    folder of its own; returns that folder and the environment that puts it first on the path."""
    tmp = tmp_path_factory.mktemp("wheel")
    # A copy of the source: setuptools' build/ folder must neither land in the checkout nor carry old files.
    source = tmp / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(*COPY_IGNORED))
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", tmp, source],
        check=True,
        timeout=300,
    )
    (wheel,) = tmp.glob("*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for shipped in ("assets/attention_nop.pt", "assets/uav.glb", "core/cli/__init__.py", "dashboard/cli.py"):
        assert shipped in names, f"{shipped} missing from {wheel.name}"
    target = tmp / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", target, wheel],
        check=True,
        timeout=300,
    )
    env = {**os.environ, "PYTHONPATH": str(target)}
    env.pop("UAV_WSN_ATTENTION_WEIGHTS", None)
    return target, env


def _run(args: list[str], env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(args, env=env, cwd=cwd, capture_output=True, text=True, timeout=120)


def test_the_installed_cli_and_dashboard_answer_help(installed, tmp_path):
    target, env = installed
    for args, prog in (
        ([str(target / "bin" / "uav-wsn"), "--help"], "uav-wsn"),
        ([sys.executable, "-m", "core", "--help"], "python -m core"),
        ([str(target / "bin" / "uav-wsn-dashboard"), "--help"], "uav-wsn-dashboard"),
        ([sys.executable, "-m", "dashboard", "--help"], "python -m dashboard"),
    ):
        done = _run(args, env, tmp_path)
        assert done.returncode == 0, done.stderr
        assert f"usage: {prog}" in done.stdout
    assert "--algo" in done.stdout and "--control-token" in done.stdout


def test_the_installed_package_plans_with_its_own_weights(installed, tmp_path):
    """Run from an empty folder: the modules and the weights come from the install, not the repository."""
    target, env = installed
    code = (
        "import core, assets; from core.solve import solve; from core.model.scenario import paper_scenario; "
        "r = solve(paper_scenario(0), 'attention', 0); print(core.__file__); print(assets.ASSETS); "
        "print(r.energy_j)"
    )
    done = _run([sys.executable, "-c", code], env, tmp_path)
    assert done.returncode == 0, done.stderr
    core_file, assets_dir, energy = done.stdout.split()
    assert Path(core_file).is_relative_to(target) and Path(assets_dir).is_relative_to(target)
    assert float(energy) > 0
