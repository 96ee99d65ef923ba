"""The documentation site in ``docs/``: it builds with warnings as errors, every code
example on its pages runs and its printed output matches, and the generated references
cover the whole CLI parser and the whole public API.

The site is built in a temporary folder by ``python -m sphinx`` (two builders: ``html``
and ``doctest``), against the same ``dampedra`` that this test imports.
"""

from __future__ import annotations

import argparse
import html as html_lib
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import dampedra
from dampedra.cli import build_parser

DOCS = Path(__file__).resolve().parent.parent / "docs"
NEEDED = ("sphinx", "myst_parser", "sphinxarg", "sphinx-mathjax-offline")
MISSING = [m for m in NEEDED if importlib.util.find_spec(m) is None]
needs_sphinx = pytest.mark.skipif(
    bool(MISSING), reason=f"documentation tools not installed ({', '.join(MISSING)}): pip install 'dampedra[docs]'"
)


def _sphinx(builder: str, out: Path, recording: "Path | None" = None) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    # document (and run the examples against) the package this test imports
    package_root = str(Path(dampedra.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join([package_root] + [p for p in [env.get("PYTHONPATH", "")] if p])
    env["MPLBACKEND"] = "Agg"
    launch = [sys.executable, "-m", "sphinx"]
    if recording is not None:
        env["DAMPEDRA_DOC_IMPORTS"] = str(recording)
        launch = [sys.executable, "-c", _RECORDING_SPHINX]
    return subprocess.run(
        launch + ["-W", "--keep-going", "-q", "-b", builder, str(DOCS), str(out),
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
    for page in ("index", "installation", "theory", "cli", "api", "benchmarks", "tutorials/index"):
        assert (html / f"{page}.html").is_file(), page


@needs_sphinx
def test_benchmarks_page_shows_the_readmes_benchmarks_section(html: Path) -> None:
    """The benchmarks page includes the README's section (one owner for each figure):
    every table row of that section, by its first cell, and every script it names."""
    readme = (DOCS.parent / "README.md").read_text()
    section = readme[readme.index("<!-- benchmarks:start -->"):readme.index("<!-- benchmarks:end -->")]
    assert section.index("<!-- benchmarks:start -->") == 0 and "\n## " not in section
    page = re.sub(r"<[^>]+>", "", (html / "benchmarks.html").read_text())
    # Sphinx's smart quotes, back to the source's characters
    plain = str.maketrans({"\u2019": "'", "\u2018": "'", "\u201c": '"', "\u201d": '"'})
    page = html_lib.unescape(page).translate(plain)
    cells = [line.split(" | ")[0].strip("| ").replace("`", "") for line in section.splitlines()
             if line.startswith("| ") and not line.startswith("| quantity")]
    assert len(cells) >= 10
    missing = [c for c in cells if " ".join(c.translate(plain).split()) not in " ".join(page.split())]
    assert not missing, missing
    for script in set(re.findall(r"benches/bench_\w+\.py", section)):
        assert script in page, script


#: Runs sphinx with a record of the modules that the examples and the package import
#: (an import statement in a doctest or in dampedra; what those modules import in turn
#: is their own business, covered by their requirements).
_RECORDING_SPHINX = r"""
import builtins, json, os, sys
_import = builtins.__import__
_seen = set()
def _recording_import(name, globals=None, locals=None, fromlist=(), level=0):
    if level == 0:
        frame = sys._getframe(1)
        importer = str((frame.f_globals or {}).get("__name__") or "").partition(".")[0]
        if importer == "dampedra" or not os.path.isfile(frame.f_code.co_filename):
            _seen.add(name.partition(".")[0])
    return _import(name, globals, locals, fromlist, level)
builtins.__import__ = _recording_import
from sphinx.cmd.build import main
try:
    code = main(sys.argv[1:])
finally:
    with open(os.environ["DAMPEDRA_DOC_IMPORTS"], "w") as f:
        json.dump(sorted(_seen), f)
sys.exit(code)
"""


@pytest.fixture(scope="module")
def doctest_run(tmp_path_factory: pytest.TempPathFactory) -> tuple:
    out = tmp_path_factory.mktemp("doctest")
    record = out / "imports.json"
    res = _sphinx("doctest", out, recording=record)
    report = (out / "output.txt").read_text() if (out / "output.txt").exists() else ""
    imported = json.loads(record.read_text()) if record.exists() else None
    return res, report, imported


@needs_sphinx
def test_every_example_runs_and_its_output_matches(doctest_run: tuple) -> None:
    res, report, _ = doctest_run
    assert res.returncode == 0, f"doctest build failed:\n{report}\n{res.stdout}\n{res.stderr}"
    m = re.search(r"^\s*(\d+) tests\s*\n\s*0 failures in tests", report, re.M)
    assert m, report
    # every page that shows Python has its examples collected (none silently dropped)
    for page in DOCS.rglob("*.md"):
        if ">>>" in page.read_text():
            name = page.relative_to(DOCS).with_suffix("").as_posix()
            assert f"Document: {name}\n" in report, f"examples of {name} were not run"
    assert int(m.group(1)) >= 100


def _requirement_closure(names: list, extras_of: dict) -> set:
    """Normalised names of the distributions that installing ``names`` brings in (their
    requirements, with extras and environment markers, followed through the installed
    metadata)."""
    from importlib import metadata

    from packaging.requirements import Requirement

    def norm(n: str) -> str:
        return re.sub(r"[-_.]+", "-", n).lower()

    todo = [Requirement(n) for n in names]
    seen: set = set()
    while todo:
        req = todo.pop()
        key = norm(req.name)
        extras = sorted(req.extras)
        if (key, tuple(extras)) in seen:
            continue
        seen.add((key, tuple(extras)))
        if key == "dampedra":
            sub = list(extras_of[""]) + [r for e in extras for r in extras_of[e]]
            todo += [Requirement(r) for r in sub]
            continue
        try:
            reqs = metadata.requires(req.name) or []
        except metadata.PackageNotFoundError:
            continue
        for text in reqs:
            r = Requirement(text)
            envs = [{"extra": e} for e in extras] or [{"extra": ""}]
            if r.marker is None or any(r.marker.evaluate(e) for e in envs):
                todo.append(r)
    return {k for k, _ in seen}


@needs_sphinx
def test_the_docs_extra_installs_what_the_examples_import(doctest_run: tuple) -> None:
    """Every third-party module that an example, or the package on an example's behalf,
    imports comes with ``pip install 'dampedra[docs]'``."""
    tomllib = pytest.importorskip("tomllib", reason="reading pyproject.toml needs Python 3.11")
    from importlib import metadata

    res, report, imported = doctest_run
    # (a failing example is the other test's to report; its imports are recorded all the same)
    assert imported is not None, f"{report}\n{res.stdout}\n{res.stderr}"
    project = tomllib.loads((DOCS.parent / "pyproject.toml").read_text())["project"]
    extras_of = dict(project["optional-dependencies"])
    extras_of[""] = project["dependencies"]
    closure = _requirement_closure(["dampedra[docs]"], extras_of)
    providers = metadata.packages_distributions()
    stdlib = set(sys.stdlib_module_names) | {"__main__", "dampedra"}
    third_party = [m for m in imported if m not in stdlib and not m.startswith("_")]
    # the recording sees the examples' own imports and the package's optional ones
    assert {"numpy", "matplotlib"} <= set(third_party), third_party
    missing = {}
    for module in third_party:
        dists = {re.sub(r"[-_.]+", "-", d).lower() for d in providers.get(module, [])}
        if dists and not dists & closure:
            missing[module] = sorted(dists)
    assert not missing, f"imported by the examples but not installed by the docs extra: {missing}"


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


# ----------------------------------------------------------------------------- offline math


def _chromium() -> "str | None":
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


@pytest.fixture(scope="module")
def offline_browser():
    """Headless Chromium with the network cut off: no name resolves, and the DevTools
    protocol's offline mode fails every network request (file:// still loads)."""
    pytest.importorskip("selenium", reason="the browser tests need selenium (the [test] extra)")
    binary, driver_path = _chromium(), shutil.which("chromedriver")
    if binary is None or driver_path is None:
        pytest.skip("the browser tests need Chromium and chromedriver (apt-get install chromium chromium-driver)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1200,900",
              "--host-resolver-rules=MAP * ~NOTFOUND", "--allow-file-access-from-files"):
        opts.add_argument(a)
    opts.binary_location = binary
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    try:
        drv = webdriver.Chrome(service=Service(driver_path), options=opts)
    except Exception as exc:  # noqa: BLE001 - any start failure of the browser is a skip
        pytest.skip(f"headless Chromium does not start here: {type(exc).__name__}: {exc}")
    drv.execute_cdp_cmd("Network.enable", {})
    drv.execute_cdp_cmd("Network.emulateNetworkConditions",
                        {"offline": True, "latency": 0, "downloadThroughput": -1, "uploadThroughput": -1})
    drv.set_script_timeout(60)
    yield drv
    drv.quit()


@needs_sphinx
def test_math_renders_offline(html: Path, offline_browser) -> None:
    """The theory page's formulas are typeset by the MathJax that ships with the site: opened
    from disk with no network, the page shows rendered formulas and no raw TeX delimiters,
    and it asked for nothing but local files."""
    drv = offline_browser
    drv.get((html / "theory.html").as_uri())
    # MathJax 3 typesets after load; wait for it (or for it to be missing)
    state = drv.execute_async_script("""
        const done = arguments[arguments.length - 1];
        const t0 = Date.now();
        (function poll() {
            if (window.MathJax && MathJax.startup && MathJax.startup.promise) {
                MathJax.startup.promise.then(() => done('typeset'), e => done('error: ' + e));
            } else if (document.readyState === 'complete' && Date.now() - t0 > 5000) {
                done('no MathJax');
            } else { setTimeout(poll, 50); }
        })();
    """)
    assert state == "typeset", state
    text = drv.execute_script("return document.querySelector('div.body, [role=main], body').innerText")
    for raw in ("\\(", "\\)", "\\[", "\\]", "\\mathbf", "$$"):
        assert raw not in text, f"raw TeX {raw!r} left on the theory page"
    rendered = drv.execute_script("return document.querySelectorAll('mjx-container').length")
    source = (html / "theory.html").read_text()
    formulas = source.count('class="math')
    assert formulas >= 20 and rendered >= formulas, (rendered, formulas)
    # a typeset formula has a size (its glyphs drawn with the shipped fonts)
    box = drv.execute_script("const r = document.querySelector('mjx-container').getBoundingClientRect();"
                             "return [r.width, r.height];")
    assert box[0] > 5 and box[1] > 5, box
    asked = drv.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
    remote = [u for u in asked if not u.startswith("file:")]
    assert remote == [], remote
    errors = [e["message"] for e in drv.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
    assert errors == [], errors


# ----------------------------------------------------------------------------- installation


def _extras() -> dict:
    tomllib = pytest.importorskip("tomllib", reason="reading pyproject.toml needs Python 3.11")
    from packaging.requirements import Requirement

    extras = tomllib.loads((DOCS.parent / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    # dask[distributed] is written dask.distributed on the page
    return {name: {(r.name + "." + "".join(sorted(r.extras))) if r.extras else r.name
                   for r in map(Requirement, reqs)} for name, reqs in extras.items()}


def test_installation_page_lists_every_extra_with_what_it_installs() -> None:
    page = (DOCS / "installation.md").read_text()
    rows = {m.group(1): {p.strip() for p in m.group(2).split(",")}
            for m in re.finditer(r"^\| `([\w-]+)` \| ([^|]+) \|", page, re.M)}
    extras = _extras()
    assert set(rows) == set(extras), (sorted(rows), sorted(extras))
    for name, reqs in extras.items():
        if name == "test":
            # 'all of the above' and its own tools
            assert set().union(*(r for n, r in extras.items() if n != "test")) <= reqs
            assert {p for p in rows[name] if not p.startswith("all of")} <= reqs, rows[name]
        else:
            assert rows[name] == reqs, (name, rows[name], reqs)


def test_installation_page_installs_from_the_source_or_a_wheel() -> None:
    """The package is not on the index yet: every ``pip install`` on the page installs the
    checkout or a wheel file (or a build tool), never ``dampedra`` by name."""
    page = (DOCS / "installation.md").read_text()
    shell = "\n".join(re.findall(r"```bash\n(.*?)```", page, re.S))
    commands = re.findall(r"pip install ([^#\n]+)", shell)
    assert len(commands) >= 4, commands
    tools = {"maturin", "ziglang"}
    for cmd in commands:
        for target in cmd.split():
            if target.startswith("-"):
                continue
            target = target.strip("'\"")
            local = target.startswith(".") or ".whl" in target
            assert local or target in tools, f"pip install {cmd.strip()}: {target} is not the source or a wheel"
    assert any(".whl" in c for c in commands) and any(c.split()[-1].strip("'\"").startswith(".") for c in commands)


# ----------------------------------------------------------------------------- numbers


def test_readme_gives_each_measured_time_once_in_its_benchmarks_section() -> None:
    """Measured times live in the README's Benchmarks section only, each quantity in one
    row, so the introduction cannot contradict the table."""
    readme = (DOCS.parent / "README.md").read_text()
    start = readme.index("\n## Benchmarks\n")
    end = readme.index("\n## ", start + 1)
    outside = readme[:start] + readme[end:]
    timing = re.compile(r"\b\d[\d,.]*\s?(?:s|ms|min) (?:wall|of CPU)\b|\b[\d,.]+ (?:states|solves)/s\b"
                        r"|\b\d[\d,.]* s\b(?= on the 2 cores)")
    assert timing.findall(outside) == [], timing.findall(outside)
    bench = readme[start:end]
    rows = [line.split(" | ")[0].strip("| ") for line in bench.splitlines() if line.startswith("| ")
            and not line.startswith("|---") and " | measured | " not in line and not line.startswith("| quantity")]
    assert len(rows) >= 10
    repeated = {r for r in rows if rows.count(r) > 1}
    assert not repeated, repeated
    assert sum("`dampedra reproduce`" in r for r in rows) == 1
