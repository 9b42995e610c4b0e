"""The documentation cannot drift from the code: the site builds with `mkdocs build --strict`,
every `python` block of the README and the pages runs (a block marked ```` ```{.python .notest} ````
is parsed only), every `swarm ...` line of a `bash` or `console` block parses with the real
argument parser and the cheap ones run, every `swarm.NAME` the text names exists, and the
generated references cover every command and every scenario key."""

from __future__ import annotations

import ast
import contextlib
import dataclasses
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
                         ("<!-- swarm:layers -->", "explanation/architecture.md"),
                         ("<!-- swarm:phases -->", "explanation/kernels.md")]:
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
    assert "units.bead_radius" in html
    api = (tmp_path / "site" / "reference" / "api" / "index.html").read_text()
    assert all(doc in api for doc in ("Bead radius in m", "Dynamic viscosity of the fluid in Pa s", "Fluid density in",
                                      "The field scale mu0 Hmax in T", "Apparent susceptibility of a bead"))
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


# ---------------------------------------------------------------- what the pages quote from commands

@dataclasses.dataclass(frozen=True)
class Quote:
    """Numbers or words a page quotes from a command. `text`: a pattern over the page (its lines
    joined by spaces) whose named groups are the quoted values; `output`: a pattern over the
    command's stdout and stderr with groups of the same names (numbers compare at the page's
    significant digits, words exactly); without one, each quoted value appears in the output
    as it is. `slow`: a command that runs for minutes."""

    page: str
    text: str
    argv: tuple
    output: str | None = None
    slow: bool = False


PHASE = ("analyze", "phase-diagram")
INFEASIBLE = ("design", "scenarios/design-paper-pair.toml", "--set", "design.targets={A=-5.0,B=10.0}", "--set",
              "design.waveforms=[{hi=0.9,lo=0.45,dbdt=0.59}]")
FLOOR_BULK = ("design", "design-robust-2", "--set", "environment.temperature=295.0", "--set", "environment.wall.height=1.5",
              "--set", "swimmers[0].count=50", "--set", "swimmers[1].count=50", "--set", "design.validation_count=250",
              "--set", "design.envelope_members=25", "--set", "design.targets.S1=20.0", "--set", "design.targets.S2=40.0")
FLOOR = ("design", "design-floor-2")
QUOTES = [
    Quote("docs/pages/how-to/analyses.md",
          r"all (?P<n>\d+) swimmers periodic\): maximum (?P<max>[\d.]+) a per cycle at c1/c2 = (?P<max_c>[\d.]+), "
          r"l1/l2 = (?P<max_l>[\d.]+) \(l1 = (?P<max_l1>[\d.]+), c1 = (?P<max_c1>[\d.]+); full loop\); minimum "
          r"−(?P<min>[\d.]+) at c1/c2 = (?P<min_c>[\d.]+), l1/l2 = (?P<min_l>[\d.]+)\.", PHASE,
          r"max: displacement (?P<max>[\d.]+) a per cycle \([^)]*\) at c1/c2 = (?P<max_c>[\d.]+), l1/l2 = "
          r"(?P<max_l>[\d.]+) \(l1 = (?P<max_l1>[\d.]+), c1 = (?P<max_c1>[\d.]+)\), full loop\n\s+min: displacement "
          r"-(?P<min>[\d.]+) a per cycle \([^)]*\) at c1/c2 = (?P<min_c>[\d.]+), l1/l2 = (?P<min_l>[\d.]+) .*"
          r"\n\s+status: ok (?P<n>\d+)\n", slow=True),
    *[Quote(page, r"`swarm validate paper-independent-control --set swimmers\[1\]\.c1=soft`: `(?P<message>[^`]+)`",
            ("validate", "paper-independent-control", "--set", "swimmers[1].c1=soft"), r"error: (?P<message>.+)\n")
      for page in ("README.md", "docs/pages/reference/commands.md")],
    Quote("docs/pages/explanation/performance.md", r'exits 3 with "(?P<reason>[^"]+)"', INFEASIBLE),
    Quote("docs/pages/how-to/robust-design.md", r"\((?P<periods>\d+) periods: (?P<rest>[\d.]+) a instead of", INFEASIBLE,
          r"plan\s+(?P<periods>\d+)x#0 .*B [\d.]+ a; (?P<rest>[\d.]+) a \(target 10 a\)"),
    Quote("docs/pages/how-to/robust-design.md", r" a instead of (?P<collapsed>[\d.]+) a\)",
          (*INFEASIBLE, "--set", "design.start=collapsed"), r"B [\d.]+ a; (?P<collapsed>[\d.]+) a \(target 10 a\)"),
    Quote("docs/pages/how-to/robust-addressing.md", r"plus the library \((?P<grid>\d+) waveforms for `design-paper-spread`",
          ("design", "scenarios/design-paper-spread.toml"), r"feasibility bound \((?P<grid>\d+) allowed waveforms", slow=True),
    Quote("docs/pages/how-to/robust-design.md", r"misses both means by (?P<miss>\d+) % \(A (?P<a>[\d.]+), B (?P<b>[\d.]+) "
          r"after three rounds\)", ("design", "scenarios/design-paper-spread.toml"), slow=True),
    *[Quote("docs/pages/how-to/floor-design.md", rf"{start}.*?\| {case} \| (?P<s1>[\d.]+) % \[[^|]*\| "
            r"(?P<s2>[\d.]+) % \[", argv, rf"\n  {case}\s+(?P<s1>[\d.]+)%.\[[^\]]*\]\s+(?P<s2>[\d.]+)%", slow=True)
      for start, argv in (("# 2. The bulk design on the floor", FLOOR_BULK), ("# 4. Plan and certify it", FLOOR))
      for case in ("as designed", "wall -0.2 a")],
    Quote("docs/pages/how-to/closed-loop.md", r"\| as designed \| (?P<o1>\d+) % \[[^|]*\| (?P<c1>\d+) % \[[^|]*\| "
          r"(?P<o2>\d+) % \[[^|]*\| (?P<c2>\d+) % \[",
          ("control", "scenarios/control-floor-2.toml", "--simulate", "--set", "control.members=100"),
          r"\n  as designed\s+S1\s+(?P<o1>[\d.]+)% \[[^\]]*\] ->\s+(?P<c1>[\d.]+)% \[[^\]]*\]!?\s+S2\s+"
          r"(?P<o2>[\d.]+)% \[[^\]]*\] ->\s+(?P<c2>[\d.]+)%", slow=True),
]


def _same(quoted: str, printed: str) -> bool:
    """A quoted number equals the printed one at the quoted significant digits; words exactly."""
    try:
        q, p = float(quoted), float(printed)
    except ValueError:
        return quoted == printed
    digits = len(re.sub(r"^0+", "", quoted.replace(".", "").lstrip("-"))) or 1
    return float(f"{p:.{digits}g}") == q


def _ran(argv: tuple):
    """(exit code, stdout + stderr) of `swarm ARGV` run once per test session, its outputs in a
    folder of their own (--out) with no progress; a shipped scenario by name or path is one command."""
    shipped = ROOT / "scenarios"
    return _run_once(tuple(str(shipped / Path(a).name) if a.endswith(".toml") and (shipped / Path(a).name).is_file()
                           else a for a in argv))


@functools.cache
def _run_once(argv: tuple):
    import tempfile

    extra = ["--no-progress"] + (["--out", tempfile.mkdtemp(prefix="swarm-docs-")]
                                 if argv[0] in ("run", "design", "optimize", "analyze", "control") else [])
    rc, out, err = run_swarm([*argv, *extra], ROOT)
    return rc, out + "\n" + err


def _page_text(page: str) -> str:
    return re.sub(r"\s*\n\s*", " ", (ROOT / page).read_text())


def _check_quote(q: Quote):
    m = re.search(q.text, _page_text(q.page))
    assert m, f"{q.page}: the statement {q.text!r} is gone (quote the command anew, or drop this check)"
    rc, out = _ran(q.argv)
    assert rc not in (None, 2) or q.argv[0] == "validate", f"`swarm {' '.join(q.argv)}` exit {rc}: {out[-2000:]}"
    if q.output is None:
        missing = [v for v in m.groupdict().values() if v not in out]
        assert missing == [], f"{q.page}: `swarm {' '.join(q.argv)}` no longer prints {missing}"
        return
    o = re.search(q.output, out, re.S)
    assert o, f"`swarm {' '.join(q.argv)}` no longer prints {q.output!r}:\n{out[-3000:]}"
    bad = {k: (v, o.group(k)) for k, v in m.groupdict().items() if not _same(v, o.group(k))}
    assert bad == {}, f"{q.page} quotes (page, command) {bad} from `swarm {' '.join(q.argv)}`"


@pytest.mark.parametrize("q", [pytest.param(q, marks=[pytest.mark.slow] if q.slow else []) for q in QUOTES],
                         ids=lambda q: f"{Path(q.page).stem}:{' '.join(q.argv)[:50]}")
def test_what_the_pages_quote_is_what_the_command_prints(q):
    _check_quote(q)


def test_a_changed_number_fails_the_quote():
    q = QUOTES[0]
    page = _page_text(q.page)
    assert _same("1.869", "1.8692") and _same("1", "1") and _same("4096", "4096") and not _same("42", "48.3")
    assert not _same("0.688", "0.6895") and _same("-0.688", "-0.68845") and not _same("soft", "hard")
    m = re.search(q.text, page)
    assert m and not _same(m.group("n"), "4095")


def test_the_grid_of_allowed_triangles_is_the_one_the_page_counts():
    from swarm.addressing.bound import bound_library
    from swarm.addressing.library import library, triangle

    per_rate = len(bound_library(library([triangle(0.9, 0.45, 0.59)]))) - 1  # the grid at one rate, less the library
    m = re.search(r"a grid of (\d+) allowed clipped triangles per slew rate", _page_text("docs/pages/how-to/robust-addressing.md"))
    assert m and int(m.group(1)) == per_rate


# ---------------------------------------------------------------- exit codes the pages state

SLOW_DESIGNS = re.compile(r"design-(robust-\d|paper-spread|floor-\d)")  # minutes each


def exit_statements() -> list[tuple[str, tuple, int]]:
    """(page, argv, code) of every exit code a page states for a whole command: a `swarm ...`
    line of a bash block whose comment says `exit N`, and a command or a shipped design's name
    in backticks that the same sentence says exits N (`swarm design X` for a name)."""
    from swarm.scenario import shipped_dir

    names = {p.stem for p in shipped_dir().glob("design-*.toml")}
    out = []
    for page in PAGES:
        rel = str(page.relative_to(ROOT))
        text = page.read_text()
        for _, _, code in [b for b in blocks({"bash"}) if b[0] == page.relative_to(ROOT)]:
            for line in code.replace("\\\n", " ").splitlines():
                m = re.match(r"\s*swarm (.+?)\s+#.*\bexit (\d)\b", line)
                if m:
                    out.append((rel, tuple(shlex.split(m.group(1))), int(m.group(2))))
        prose = re.sub(r"\s*\n\s*", " ", FENCE.sub("", text))
        for m in re.finditer(r"`(swarm [^`]+|[a-z0-9-]+)`[^`.;]{0,60}?\bexits? (?:with code )?(\d)\b", prose):
            words = shlex.split(m.group(1))
            if words[0] == "swarm" and len(words) > 2 and _parses(words[1:]):  # not a quoted message
                out.append((rel, tuple(words[1:]), int(m.group(2))))
            elif words[0] in names:
                out.append((rel, ("design", f"scenarios/{words[0]}.toml"), int(m.group(2))))
    return out


def _parses(argv) -> bool:
    try:
        with contextlib.redirect_stderr(io.StringIO()):
            build_parser().parse_args(argv)
    except SystemExit as e:
        return e.code == 0
    return True


def _key(argv: tuple) -> tuple:
    """A command's identity: a shipped scenario by its name, however the page spells its path."""
    return tuple(Path(a).stem if a.endswith(".toml") else a for a in argv)


def test_the_pages_agree_on_every_exit_code():
    said = {}
    for page, argv, code in exit_statements():
        said.setdefault(_key(argv), set()).add((code, page))
    assert {("design", "design-robust-2"), ("design", "design-paper-spread"), _key(INFEASIBLE)} <= set(said)
    assert {k: v for k, v in said.items() if len({c for c, _ in v}) > 1} == {}


@pytest.mark.parametrize("argv,code", [
    pytest.param(argv, code, marks=[pytest.mark.slow] if SLOW_DESIGNS.search(" ".join(argv)) else [])
    for argv, code in sorted({_key(a): c for _, a, c in exit_statements()}.items())],
    ids=lambda v: " ".join(v)[:60] if isinstance(v, tuple) else str(v))
def test_every_stated_exit_code_is_the_commands(argv, code):
    argv = tuple(f"scenarios/{a}.toml" if i == 1 and argv[0] == "design" else a for i, a in enumerate(argv))
    rc, out = _ran(argv)
    assert rc == code, f"`swarm {' '.join(argv)}` exits {rc}, the pages say {code}:\n{out[-2000:]}"


def test_the_pictured_cycles_are_what_the_pages_command_draws(tmp_path):
    """The flagship's figure on the home and getting-started pages: the caption's cycle count
    is what the getting-started page's command simulates, and the picture is the figure that
    command writes (same size)."""
    from matplotlib.image import imread

    from swarm.outputs.recording import read_recording

    image = DOCS / "pages" / "images" / "figure-triangle.png"
    counts = {p.name: re.findall(r"!\[The triangle optimum, (\d+) cycles from the periodic state", p.read_text())
              for p in (DOCS / "pages" / "index.md", DOCS / "pages" / "tutorials" / "getting-started.md")}
    assert all(len(c) == 1 for c in counts.values()) and len({c[0] for c in counts.values()}) == 1, counts
    page = Path("docs/pages/tutorials/getting-started.md")
    argv = next(a for p, a in command_lines() if p == page and "run.start=steady" in a)
    i = argv.index("--out")
    rc, out, err = run_swarm([*argv[:i], *argv[i + 2:], "--no-progress", "--out", str(tmp_path)], ROOT)
    assert rc == 0, err
    rec = read_recording(tmp_path / "paper-triangle-optimum.rrd")
    t0, t1 = rec.time_span()
    period = float(re.search(r"period ([\d.]+) tau", out).group(1))
    assert round((t1 - t0) / period, 3) == int(next(iter(counts.values()))[0])
    assert imread(tmp_path / "paper-triangle-optimum.png").shape == imread(image).shape
