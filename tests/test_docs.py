"""The documentation site in ``docs/``: it builds with warnings as errors, every code
example on its pages runs and its printed output matches, and the generated references
cover the whole CLI parser and the whole public API.

The site is built in a temporary folder by ``python -m sphinx`` (two builders: ``html``
and ``doctest``), against the same ``dampedra`` that this test imports.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import dampedra
from dampedra.cli import build_parser

DOCS = Path(__file__).resolve().parent.parent / "docs"
NEEDED = ("sphinx", "myst_parser", "sphinxarg")
MISSING = [m for m in NEEDED if importlib.util.find_spec(m) is None]
needs_sphinx = pytest.mark.skipif(
    bool(MISSING), reason=f"documentation tools not installed ({', '.join(MISSING)}): pip install 'dampedra[docs]'"
)


def _sphinx(builder: str, out: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    # document (and run the examples against) the package this test imports
    package_root = str(Path(dampedra.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join([package_root] + [p for p in [env.get("PYTHONPATH", "")] if p])
    env["MPLBACKEND"] = "Agg"
    return subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", builder, str(DOCS), str(out),
         "-d", str(out / ".doctrees")],
        capture_output=True, text=True, env=env, timeout=300,
    )


@pytest.fixture(scope="module")
def html(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("html")
    res = _sphinx("html", out)
    assert res.returncode == 0, f"sphinx html build failed:\n{res.stdout}\n{res.stderr}"
    return out


@needs_sphinx
def test_html_builds_without_warnings(html: Path) -> None:
    for page in ("index", "installation", "theory", "cli", "api", "tutorials/index"):
        assert (html / f"{page}.html").is_file(), page


@needs_sphinx
def test_every_example_runs_and_its_output_matches(tmp_path: Path) -> None:
    res = _sphinx("doctest", tmp_path)
    report = (tmp_path / "output.txt").read_text() if (tmp_path / "output.txt").exists() else ""
    assert res.returncode == 0, f"doctest build failed:\n{report}\n{res.stdout}\n{res.stderr}"
    m = re.search(r"^\s*(\d+) tests\s*\n\s*0 failures in tests", report, re.M)
    assert m, report
    # every page that shows Python has its examples collected (none silently dropped)
    for page in DOCS.rglob("*.md"):
        if ">>>" in page.read_text():
            name = page.relative_to(DOCS).with_suffix("").as_posix()
            assert f"Document: {name}\n" in report, f"examples of {name} were not run"
    assert int(m.group(1)) >= 100


def test_python_examples_are_all_doctests() -> None:
    """Python on the pages lives in doctest blocks (so it is run and checked); plain code
    fences are shell commands only."""
    fence = re.compile(r"^```+[ \t]*\{?([\w-]*)\}?[ \t]*$", re.M)
    for page in DOCS.rglob("*.md"):
        text = page.read_text()
        langs = {lang for lang in fence.findall(text) if lang}
        assert langs <= {"doctest", "bash", "toctree", "eval-rst"}, (page.name, langs)
        outside = re.sub(r"```\{doctest\}.*?```", "", text, flags=re.S)
        assert ">>>" not in outside, f"{page.name}: a >>> example outside a doctest block"


@needs_sphinx
def test_cli_reference_covers_every_command_and_option(html: Path) -> None:
    page = (html / "cli.html").read_text()
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    commands: dict[str, argparse.ArgumentParser] = dict(sub.choices)
    assert len(commands) >= 5
    for name, p in commands.items():
        assert re.search(rf"\b{re.escape(name)}\b", page), name
        for action in p._actions:
            for opt in action.option_strings:
                if opt.startswith("--"):
                    assert opt in page, f"{name} {opt}"


@needs_sphinx
def test_api_reference_covers_all(html: Path) -> None:
    page = (html / "api.html").read_text()
    missing = [n for n in dampedra.__all__ if f'id="dampedra.{n}"' not in page]
    assert not missing, missing


def _sources() -> list[Path]:
    root = DOCS.parent
    files = [root / "README.md"]
    for folder, pattern in (("python", "*.py"), ("rust", "*.rs"), ("benches", "*.py"), ("tests", "*.py")):
        files += sorted((root / folder).rglob(pattern))
    return files


def test_code_citations_name_sections_of_the_theory_page() -> None:
    """Comments, docstrings and help texts cite the theory page as docs/theory, a colon and
    a section title; every such title is a heading of ``docs/theory.md``, and no citation points
    to a design document outside the repository."""
    titles = re.findall(r"^#+ (.+)$", (DOCS / "theory.md").read_text(), re.M)
    cited = 0
    outside = "DES" + "IGN"
    for path in _sources():
        if path == Path(__file__).resolve():
            continue
        text = path.read_text(errors="replace")
        assert outside not in text, f"{path}: cites {outside}, a document outside the repository"
        for m in re.finditer(r"docs/theory" + r": (.+)", text):
            cited += 1
            assert any(m.group(1).startswith(t) for t in titles), f"{path}: no section {m.group(1)!r}"
    assert cited >= 40
