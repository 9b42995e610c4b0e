"""The documentation cannot drift from the code: the site builds with `mkdocs build --strict`,
every `python` block of the README and the pages runs (a block marked ```` ```{.python .notest} ````
is parsed only), every `swarm ...` line of a `bash` or `console` block parses with the real
argument parser and the cheap ones run, every `swarm.NAME` the text names exists, and the
generated references cover every command and every scenario key."""

from __future__ import annotations

import ast
import contextlib
import doctest
import functools
import importlib
import importlib.util
import io
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from swarm.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted([ROOT / "README.md", *DOCS.glob("*.md"), *(DOCS / "pages").rglob("*.md")])
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```", re.S | re.M)
CHEAP_RUNS = {"paper-triangle-optimum", "paper-cosine-optimum", "paper-independent-control"}


def hooks():
    spec = importlib.util.spec_from_file_location("swarm_docs_hooks", DOCS / "hooks.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


# the fence openings the site's Markdown (pymdownx.superfences) renders as code: a language,
# a language with a title (```toml title="NAME"), or classes (```{.python .notest})
RENDERED_INFO = re.compile(r'^(|[a-z]+|[a-z]+ title="[^"]+"|\{\.[a-z]+( \.[a-z]+)*\})$')


def language(info: str) -> str:
    """The language of a fence's info string: its first word, or its first class in braces."""
    words = info.strip().strip("{}").split()
    return words[0].lstrip(".") if words else ""


def blocks(kinds):
    """(page, info string, code) of every fenced block whose language is one of `kinds`."""
    out = []
    for page in PAGES:
        for m in FENCE.finditer(page.read_text()):
            info = m.group(1).strip()
            if language(info) in kinds:
                out.append((page.relative_to(ROOT), info, m.group(2)))
    return out


def test_every_list_starts_after_a_blank_line():
    """The site's Markdown reads a list that follows a line of text directly as more of that
    paragraph (GitHub does not): a blank line goes before it."""
    bad = []
    for page in PAGES:
        fence = False
        lines = page.read_text().splitlines()
        for i in range(1, len(lines)):
            fence = fence != lines[i - 1].startswith("```")
            prev = lines[i - 1]
            if (not fence and re.match(r"(- |\* |\d+\. )", lines[i]) and prev.strip()
                    and not re.match(r"\s*(- |\* |\d+\. )", prev) and not prev.startswith(("  ", "|", "#", "<"))):
                bad.append(f"{page.relative_to(ROOT)}:{i + 1}")
    assert bad == []


def test_every_fence_is_one_the_site_renders():
    """An info string the site's Markdown does not take (```python notest) turns the block into
    a paragraph of text on the site."""
    bad = [(page.relative_to(ROOT), m.group(1)) for page in PAGES for m in FENCE.finditer(page.read_text())
           if not RENDERED_INFO.match(m.group(1).strip())]
    assert bad == []
    assert RENDERED_INFO.match("{.python .notest}") and not RENDERED_INFO.match("python notest")


def command_lines():
    """(page, argv) of every `swarm ...` command in the bash and console blocks."""
    out = []
    for page, _, code in blocks({"bash", "console", "sh"}):
        for line in code.replace("\\\n", " ").splitlines():
            line = re.sub(r"^\$ ", "", line.strip())
            for part in line.split("&&"):
                words = shlex.split(part, comments=True)
                if words and words[0] == "swarm":
                    out.append((page, words[1:]))
    return out


def test_the_pages_have_code_to_check():
    assert len(blocks({"python"})) >= 4 and len(command_lines()) >= 30


@pytest.mark.parametrize("page,argv", command_lines(), ids=lambda v: " ".join(v) if isinstance(v, list) else str(v))
def test_every_command_line_parses(page, argv):
    try:
        build_parser().parse_args(argv)
    except SystemExit as e:
        assert e.code == 0, f"{page}: `swarm {' '.join(argv)}` does not parse"


def run_swarm(argv, cwd):
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main(argv)
            except SystemExit as e:
                rc = e.code
    finally:
        os.chdir(old)
    return rc, out.getvalue(), err.getvalue()


@functools.cache
def _given_files() -> dict:
    """Per page, the files it gives the reader to save: its blocks ```` ```toml title="NAME" ````."""
    files = {}
    for p, info, code in blocks({"toml"}):
        m = re.search(r'title="([^"]+)"', info)
        if m:
            files.setdefault(p, {})[m.group(1)] = code
    return files


def page_files(page) -> dict[str, str]:
    return _given_files().get(page, {})


def cheap(page, argv) -> bool:
    if "--help" in argv or (argv and argv[0] in ("list", "validate")):
        return True
    return (len(argv) > 1 and argv[0] == "run" and "--cluster" not in argv
            and (Path(argv[1]).stem in CHEAP_RUNS or argv[1] in page_files(page)))


@pytest.mark.parametrize("page,argv", [c for c in command_lines() if cheap(*c)],
                         ids=lambda v: " ".join(v) if isinstance(v, list) else str(v))
def test_cheap_command_lines_run(page, argv, tmp_path):
    """Run where the reader would: in the checkout, or, for a file the page gives, in a folder
    holding what the page says to save."""
    argv = list(argv)
    cwd = ROOT
    files = page_files(page)
    if len(argv) > 1 and argv[1] in files:
        cwd = tmp_path / "reader"
        cwd.mkdir()
        for name, text in files.items():
            (cwd / name).write_text(text)
    if argv[0] == "run":
        if "--out" in argv:
            i = argv.index("--out")
            del argv[i:i + 2]
        argv += ["--no-progress", "--out", str(tmp_path / "out")]
    rc, out, err = run_swarm(argv, cwd)
    assert rc == 0, f"{page}: `swarm {' '.join(argv)}` exit {rc}: {err}"
    if argv[0] == "run":
        assert out.strip() and any((tmp_path / "out").iterdir())


def test_the_tutorial_shows_what_its_own_scenario_prints(tmp_path):
    """The getting-started page's own scenario prints the table the page shows, row for row."""
    page = Path("docs/pages/tutorials/getting-started.md")
    files = page_files(page)
    assert list(files) == ["my-swimmer.toml"]
    (tmp_path / "my-swimmer.toml").write_text(files["my-swimmer.toml"])
    shown = [code for p, info, code in blocks({"text"}) if p == page]
    assert len(shown) == 1
    rc, out, err = run_swarm(["run", "my-swimmer.toml", "--no-progress"], tmp_path)
    assert rc == 0, err
    assert "nothing will be written" in err  # no [output] and no --out, as the page says
    rows = out.splitlines()[1:4]
    assert rows == shown[0].strip().splitlines(), out


@pytest.mark.parametrize("page,info,code", blocks({"python"}), ids=lambda v: str(v)[:40])
def test_python_blocks_run(page, info, code, tmp_path):
    if ".notest" in info.strip("{}").split():
        ast.parse(code)  # not meant to run, but it must be Python
        return
    old = os.getcwd()
    os.chdir(tmp_path)
    try:
        if code.lstrip().startswith(">>> "):
            test = doctest.DocTestParser().get_doctest(code, {}, str(page), str(page), 0)
            runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
            result = runner.run(test, out=lambda s: None)
            assert result.failed == 0, f"{page}: {result.failed} of {result.attempted} examples differ"
        else:
            from swarm.fields import registry
            from swarm.optimize import objective as objectives

            sys.path.insert(0, str(ROOT))
            known, known_objectives = set(registry.kinds()), set(objectives.names())
            try:
                exec(compile(code, str(page), "exec"), {"__name__": "__docs__"})
            finally:
                sys.path.remove(str(ROOT))
                for kind in set(registry.kinds()) - known:  # a page's example kind stays in its page
                    registry.unregister(kind)
                for name in set(objectives.names()) - known_objectives:  # and so does its objective
                    objectives.unregister(name)
    finally:
        os.chdir(old)


NAME = re.compile(r"(?<![\w/.-])swarm(?:\.[A-Za-z_]\w*)+")


def missing_names(text: str) -> list[str]:
    """The dotted `swarm.X.Y` names in `text` that do not exist (modules or attributes)."""
    bad = []
    for name in sorted(set(NAME.findall(text))):
        parts = name.split(".")
        obj, i = importlib.import_module("swarm"), 1
        for i in range(1, len(parts)):
            if hasattr(obj, parts[i]):
                obj = getattr(obj, parts[i])
                continue
            try:
                obj = importlib.import_module(".".join(parts[:i + 1]))
            except ModuleNotFoundError:
                if parts[i] in ("py", "toml", "rrd", "csv", "png", "md"):  # a file name, not a name
                    break
                bad.append(name)
                break
    return bad


def test_names_the_pages_mention_exist():
    bad = {str(p.relative_to(ROOT)): missing_names(p.read_text()) for p in PAGES}
    assert not {p: b for p, b in bad.items() if b}


def test_a_name_that_no_longer_exists_is_caught():
    assert missing_names("use `swarm.Solver(method=...)` or swarm.fields.Nope") == ["swarm.Solver",
                                                                                 "swarm.fields.Nope"]
    assert missing_names("swarm.Settings, swarm.engine.chunk, swarm.scenario.schema.Table") == []


def test_the_command_reference_covers_every_command_and_option():
    h = hooks()
    text = h.commands()
    for line, parser in h.command_parsers():
        assert f"### `{line}`" in text
        for action in parser._actions:
            for flag in action.option_strings:
                if flag not in ("-h", "--help"):
                    assert f"`{flag}`" in text, (line, flag)
    assert "`swarm analyze phase-diagram`" in text and "`swarm cluster job-script`" in text


def test_every_scenario_key_has_its_meaning():
    h = hooks()
    keys, meanings = h.recorded_keys(), h.meanings()
    assert {"swimmers[].c1", "field.segments[].periods", "run.duration", "output.record_samples", "design.margin",
            "design.stress[].play", "optimize.spread.quantile", "analysis.max_loops", "cluster.walltime",
            "uncertainty.field.slew"} <= set(keys)
    assert {h._section(k) for k in keys} == set(h.SECTIONS)  # every section's keys, none outside one
    assert [k for k in keys if not meanings.get(k, "").strip()] == []  # a key the loader reads, undescribed
    assert [k for k in meanings if k not in keys] == []  # a meaning of a key the loader no longer reads


def test_generated_pages_are_used():
    for marker, page in [("<!-- swarm:commands -->", "reference/commands.md"),
                         ("<!-- swarm:scenario-keys -->", "reference/scenario.md"),
                         ("<!-- swarm:shipped -->", "reference/scenario.md"),
                         ("<!-- swarm:layers -->", "explanation/architecture.md")]:
        assert marker in (DOCS / "pages" / page).read_text()


def test_readme_is_short_and_links_exist():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) < 200
    assert "pip install -e . && swarm run scenarios/paper-triangle-optimum.toml" in text
    assert 'pip install -e ".[test]" && python -m pytest' in text
    for page in PAGES:
        for target in re.findall(r"\]\(([^)#\s]+)", page.read_text()):
            if not re.match(r"[a-z]+:", target):
                assert (page.parent / target).exists(), f"{page.relative_to(ROOT)}: {target} does not exist"


def test_site_builds_strict(tmp_path):
    """The CI command: mkdocs build --strict -f docs/mkdocs.yml"""
    pytest.importorskip("mkdocs", reason="mkdocs is not installed (pip install -e '.[docs]')")
    pytest.importorskip("material", reason="mkdocs-material is not installed (pip install -e '.[docs]')")
    pytest.importorskip("mkdocstrings", reason="mkdocstrings is not installed (pip install -e '.[docs]')")
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
           "NO_MKDOCS_2_WARNING": "1"}
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(DOCS / "mkdocs.yml"),
                        "-d", str(tmp_path / "site")], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (tmp_path / "site" / "reference" / "commands" / "index.html").is_file()
    html = (tmp_path / "site" / "reference" / "scenario" / "index.html").read_text()
    assert "swimmers[].c1" in html
    site = {str(p.relative_to(tmp_path / "site")): p.read_text() for p in (tmp_path / "site").rglob("*.html")}
    assert [p for p, t in site.items() if "<p>```" in t] == []  # no code block came out as text
    # a pipe in a table's code reads as one (GitHub's escape `\|` shows its backslash on the site)
    assert [p for p, t in site.items() if re.search(r"<code>[^<]*\\\|", t)] == []
    assert '<span class="filename">my-swimmer.toml</span>' in site["tutorials/getting-started/index.html"]
    commands = site["reference/commands/index.html"]
    assert "[--device cpu|cuda|auto]" in commands and "<code>N|NC,NL</code>" in commands
    about = site["about/index.html"]
    assert "<code>&lt;!-- swarm:commands --&gt;</code>" in about  # quoted there, not replaced by the table
    assert "Run a scenario: steady-state velocities" not in about


def test_the_layout_names_every_package_and_module():
    """The layout on the about page lists every folder of swarm/ and every module of swarm/engine."""
    text = (DOCS / "pages" / "about.md").read_text()
    layout = text.split("## Layout and development", 1)[1].split("```", 2)[1]
    for d in sorted(p.name for p in (ROOT / "swarm").iterdir() if p.is_dir() and (p / "__init__.py").exists()):
        if d not in ("kernels", "scenarios"):  # the two installed copies, listed at the top level
            assert re.search(rf"^\s+{d}/", layout, re.M), f"swarm/{d}/ is missing from the layout"
    for m in sorted((ROOT / "swarm" / "engine").glob("*.py")):
        if m.stem != "__init__":
            assert m.name in layout, f"swarm/engine/{m.name} is missing from the layout"


def test_no_progress_promises_what_it_does(tmp_path):
    """`--no-progress` silences progress, not warnings: every command's help and the pages say
    so, and a run that warns shows its warning and nothing else."""
    from swarm.cli.options import NO_PROGRESS

    h = hooks()
    for line, parser in h.command_parsers():
        assert parser._option_string_actions["--no-progress"].help.startswith(NO_PROGRESS), line
    for page in (ROOT / "README.md", DOCS / "pages" / "reference" / "commands.md"):
        text = page.read_text().replace("\n", " ")
        assert "`--no-progress` (no progress on stderr; warnings and errors still go there)" in text, page
        assert "nothing on stderr but errors" not in text, page
    rc, out, err = run_swarm(["run", "paper-triangle-optimum", "--set", "output={}", "--no-progress"], tmp_path)
    assert rc == 0 and out.strip()
    lines = err.strip().splitlines()
    assert lines and all(s.startswith("swarm run: warning: ") for s in lines), err
    assert "nothing will be written" in err
