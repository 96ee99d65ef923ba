"""Portable wheels (slow tier): the maintainers' wheel command builds an abi3 manylinux2014
wheel, and that wheel, installed with the plot extra into a fresh virtual environment
outside the source tree, runs ``dampedra --version`` and ``dampedra reproduce``.

Needs maturin, ziglang (the linker) and a package index for the dependencies; several
minutes on two cores. Run with ``python -m pytest -m slow tests/test_wheel.py``.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(shutil.which("maturin") is None, reason="maturin not installed: pip install maturin"),
    pytest.mark.skipif(importlib.util.find_spec("ziglang") is None, reason="ziglang not installed: pip install ziglang"),
]


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float) -> subprocess.CompletedProcess[str]:
    res = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"{' '.join(cmd)} failed ({res.returncode}):\n{res.stdout[-4000:]}\n{res.stderr[-4000:]}"
    return res


def test_manylinux2014_wheel_installs_and_runs_in_a_fresh_venv(tmp_path: Path) -> None:
    dist = tmp_path / "dist"
    build_env = dict(os.environ)
    _run(["maturin", "build", "--zig", "--compatibility", "manylinux2014", "-o", str(dist)],
         cwd=ROOT, env=build_env, timeout=1800)
    wheels = sorted(dist.glob("*.whl"))
    assert len(wheels) == 1, wheels
    wheel = wheels[0]
    assert "-cp39-abi3-manylinux2014_x86_64" in wheel.name, wheel.name

    # a fresh environment in a folder outside the source tree, with nothing of the
    # checkout on its path
    work = tmp_path / "user"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["MPLBACKEND"] = "Agg"
    venv = work / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], cwd=work, env=env, timeout=300)
    py = venv / "bin" / "python"
    _run([str(py), "-m", "pip", "install", "--quiet", f"{wheel}[plot]"], cwd=work, env=env, timeout=1200)

    where = _run([str(py), "-c", "import dampedra, sys; print(dampedra.__file__)"], cwd=work, env=env, timeout=120)
    assert Path(where.stdout.strip()).resolve().is_relative_to(venv.resolve()), where.stdout

    exe = venv / "bin" / "dampedra"
    version = _run([str(exe), "--version"], cwd=work, env=env, timeout=120)
    import dampedra

    assert version.stdout.strip() == f"dampedra {dampedra.__version__}", version.stdout

    out = work / "results"
    _run([str(exe), "reproduce", "--out", str(out), "--resolution", "128", "-q"], cwd=work, env=env, timeout=1200)
    for name in ("report.md", "table1.csv", "table1.md", "case2.json", "case3.json", "case1.png", "table1.png"):
        f = out / name
        assert f.is_file() and f.stat().st_size > 0, name
    report = (out / "report.md").read_text()
    assert f"dampedra {dampedra.__version__}" in report
    # the five strategy pairs of the paper's Table 1, with the paper's numbers beside them
    lines = (out / "table1.csv").read_text().splitlines()
    paper = [float(line.split(",")[5]) for line in lines[1:] if line.strip()]
    assert paper == [0.79, 0.86, 0.0, 1.56, 0.72], lines
    # the portable build computes what the development build computes: the same
    # (deterministic) files from this checkout's package
    here = tmp_path / "here"
    here.mkdir()  # outside the current directory: reproduce creates no folder there
    _run([sys.executable, "-m", "dampedra", "reproduce", "--out", str(here), "--resolution", "128", "-q"],
         cwd=ROOT, env=dict(os.environ, MPLBACKEND="Agg"), timeout=1200)
    for name in ("table1.csv", "case2.json", "case3.json", "report.md"):
        assert (out / name).read_text() == (here / name).read_text(), name
