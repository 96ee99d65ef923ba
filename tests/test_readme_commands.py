"""The README's two commands on a fresh clone in a fresh virtual environment (slow tier).

The first command is run as the README writes it (it installs the package with the plot
extra and reproduces the paper into ``results/``). The second installs the test extras
and runs every test; running the whole suite inside a test would run this test again, so
here its install runs as written and the suite is collected with what it installed (a
missing extra or an import error fails the collection). ``.ci/run`` runs the second
command in full on a clean clone.

Needs git, a Rust toolchain and a package index for the dependencies; about ten minutes
on two cores. Run with ``python -m pytest -m slow tests/test_readme_commands.py``.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(shutil.which("git") is None or shutil.which("cargo") is None,
                       reason="needs git and a Rust toolchain (cargo)"),
    pytest.mark.skipif(not (ROOT / ".git").exists(), reason="not a git checkout"),
]


def readme_commands() -> list[str]:
    """The two commands of the README's first code block, in order."""
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```bash\n(.*?)```", text, re.S)
    assert block, "the README opens with a bash block"
    lines = [ln.strip() for ln in block.group(1).splitlines() if ln.strip()]
    assert len(lines) == 2, lines
    return lines


def _run(cmd: str, cwd: Path, env: dict[str, str], timeout: float) -> subprocess.CompletedProcess[str]:
    res = subprocess.run(["bash", "-c", cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"{cmd} failed ({res.returncode}):\n{res.stdout[-4000:]}\n{res.stderr[-4000:]}"
    return res


def test_readme_commands_on_a_fresh_clone(tmp_path: Path) -> None:
    first, second = readme_commands()
    assert first.startswith("pip install ") and "dampedra reproduce" in first, first
    assert second.startswith("pip install -e '.[test]'") and second.endswith("python -m pytest"), second
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True, timeout=300)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env.update(PATH=f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}", VIRTUAL_ENV=str(venv), MPLBACKEND="Agg",
               PIP_DISABLE_PIP_VERSION_CHECK="1")
    # the first command, as written
    _run(first, clone, env, timeout=2400)
    results = clone / "results"
    for name in ("report.md", "table1.csv", "table1.md", "case2.json", "case3.json", "case1.png", "example5.png"):
        f = results / name
        assert f.is_file() and f.stat().st_size > 0, name
    where = _run("python -c 'import dampedra; print(dampedra.__file__)'", tmp_path, env, timeout=120)
    assert Path(where.stdout.strip()).resolve().is_relative_to(clone.resolve()) or \
        Path(where.stdout.strip()).resolve().is_relative_to(venv.resolve()), where.stdout
    # the second command: its install as written, then the suite collected with it
    install = second.split(" && ")[0]
    _run(install, clone, env, timeout=2400)
    collected = _run("python -m pytest --collect-only -q -p no:cacheprovider -n 0", clone, env, timeout=600)
    count = re.search(r"(\d+) tests? collected", collected.stdout)
    assert count and int(count.group(1)) > 1000, collected.stdout[-2000:]
    assert "error" not in collected.stdout.lower().split("collected")[-1], collected.stdout[-2000:]
