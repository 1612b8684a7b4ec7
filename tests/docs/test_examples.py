"""The code examples of the README and of the documentation run, so that none can rot.

What is executed:

- Python: the README's ``python`` blocks; on every documentation page the ``>>>``
  examples (as doctests: the printed output must match) and the ``.. code-block::
  python`` blocks, in page order in one namespace per page (a block may use what an
  example above it made).
- ``ringfold ...`` command lines: of the README's ``bash`` blocks and inline code spans,
  and of the pages' ``console`` (``$ ringfold ...``; output lines shown under a command
  must appear in what it prints, one ending in ``...`` as the start of a printed line) and
  ``bash`` blocks. They run in-process through
  click's test runner, in a temporary working directory per page, after the page's
  captioned file blocks (``:caption: stadium.json``) are written there; the README's
  JSON ring and TOML study are written as the files its commands name.
- Commands too expensive for CI, or that never end (a server), are only *parsed*
  against the real click command tree: the subcommand is resolved and its context made
  with the arguments, so a renamed subcommand or option, or a bad value, still fails.
  :data:`PARSE_ONLY` lists each with the reason; :func:`parse_only_reason` adds the
  rules that hold whatever the list says (servers, CalculiX runs).
- Not run: the README's first two blocks (installation; checked elsewhere, but the
  second's test command must be what ``.ci/run`` runs), usage synopses (lines with
  placeholders such as ``[--out DIR]``), and shell lines other than ``ringfold ...``
  (``python3 -m venv``, ``pip``, ``sphinx-build``).
"""

from __future__ import annotations

import doctest
import json
import re
import shlex
import shutil
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from ringfold.cli import main
from ringfold.results import Model

from .snippets import (README, ROOT, Command, console_commands, is_synopsis, readme_blocks, readme_inline_commands,
                       rst_blocks, rst_files, shell_commands)

# Exact command lines that are only parsed, with why. Everything else is run.
PARSE_ONLY = {
    # README
    "ringfold states": "the default hexagon's full state search (both models, ~15 s); the same search runs for "
                       "`ringfold states --polygon 6 --curvature 3`",
    "ringfold atlas": "the hexagon's atlas over 101 curvatures, about 9 minutes",
    "ringfold study all": "every study of the source study, about 10 minutes",
    "ringfold study hexagon": "12 rod and full-ring folds and a report, minutes (tests/studies cover studies)",
    "ringfold study --spec my_rings.toml --out ringfold-out/studies/mine":
        "full-ring folds of a double-layer ring and the eight, about a minute; the file itself is checked by "
        "test_readme_study_file_is_valid",
    "ringfold sweep --polygon 6 --curvature admissible:50 --out ringfold-out/hexagon.nc":
        "starts a local Dask cluster for 50 folds (tests/studies/test_sweep.py covers the cluster)",
    "ringfold inverse --polygon 4 --layers 2": "root and packing searches with the full-ring model, minutes",
    # documentation pages
    "ringfold fold --polygon 6 --curvature 0 --model der --contact --nodes 120 --out ringfold-out/contact":
        "self-contact fold, about 15 s (tests/models/test_contact.py covers contact)",
    "ringfold atlas --polygon 6 --curvature -1.8,0,2 --serial --out ringfold-out/atlas-hexagon.nc":
        "three full state searches, about 30 s",
    "ringfold atlas --polygon 6 --curvature admissible:101": "101 state searches, about 9 minutes",
    "ringfold study all --workers 2": "every study of the source study, about 10 minutes",
    "ringfold study double-square --contact --no-animations":
        "six double-layer folds with and without contact, minutes (tests/studies/test_studies.py runs --contact)",
    "ringfold sweep --polygon 4,6,8 --curvature admissible:20 --aspect 2:8:4 --out ringfold-out/grid.nc":
        "240 folds on a local Dask cluster",
    "ringfold sweep --polygon 6 --curvature -2:3 --aspect 2:8 --random 200 --seed 1 --out ringfold-out/random.nc":
        "200 folds on a local Dask cluster",
}

# Parsed on the documentation pages although the README test runs the same line.
RUN_IN_README = {"ringfold states --polygon 6 --curvature 3"}


def parse_only_reason(command: Command, *, page: str) -> str | None:
    """Why ``command`` is only parsed, or None when it runs."""
    argv = command.argv
    sub = argv[1] if len(argv) > 1 else ""
    if sub == "serve":
        return "starts a web server that runs until it is stopped (tests/serve drive the designer)"
    if sub == "fe" and argv[2:3] == ("run",) or "--model" in argv and argv[argv.index("--model") + 1:][:1] == ("fe",):
        return "a CalculiX run, minutes (tests/models/test_fe_ccx.py runs ccx)"
    if sub == "compare" and "--no-fe" not in argv:
        return "includes a CalculiX run, minutes"
    if sub == "fe" and argv[2:3] == ("export",) and "--torsion-calibration" not in argv and not shutil.which("ccx"):
        return "the torsion calibration needs ccx, which is not installed here"
    if page != "README.md" and command.text in RUN_IN_README:
        return "the README test runs the same command"
    reason = PARSE_ONLY.get(command.text)
    return reason


def parse_command(argv: tuple[str, ...]) -> click.Context:
    """Resolve ``argv`` through the real command tree and make the leaf's context (parses every option)."""
    assert argv[0] == "ringfold", argv
    args = list(argv[1:])
    if not args or args[0].startswith("-"):  # the group's own options (--help, --version): nothing to resolve
        return click.Context(main, info_name="ringfold")
    ctx = click.Context(main, info_name="ringfold")
    command: click.Command = main
    while isinstance(command, click.Group):
        name, sub, args = command.resolve_command(ctx, args)
        assert sub is not None, f"no subcommand in {argv}"
        if isinstance(sub, click.Group):
            ctx = click.Context(sub, info_name=name, parent=ctx)
        else:
            return sub.make_context(name, list(args), parent=ctx)
        command = sub
    raise AssertionError("unreachable")


def run_command(command: Command) -> str:
    """Run a command in-process (in the current directory); return what it printed."""
    result = CliRunner().invoke(main, list(command.argv[1:]), catch_exceptions=False)
    assert result.exit_code == 0, (f"{command.source}:{command.line}: `{command.text}` exited with {result.exit_code}:\n"
                                   f"{result.output}")
    return result.output


def check_command(command: Command, *, page: str) -> str:
    """Parse ``command``; run it unless it is parse-only; check its shown output. Returns 'run' or 'parsed'."""
    parse_command(command.argv)  # both kinds: the command line must be one the tree accepts
    if parse_only_reason(command, page=page) is not None:
        return "parsed"
    output = run_command(command)
    printed = {" ".join(line.split()) for line in output.splitlines()}
    for line in command.expected_output:
        wanted = " ".join(line.split())
        # a documented line ending in "..." stands for every printed line that begins with it
        found = (any(p.startswith(wanted[:-3]) for p in printed) if wanted.endswith("...") else wanted in printed)
        assert found, (f"{command.source}:{command.line}: `{command.text}` no longer "
                       f"prints the documented line\n  {line}\nit printed:\n{output}")
    return "run"


# --- the README ------------------------------------------------------------------------

def _readme_commands() -> list[Command]:
    blocks = readme_blocks()
    found = []
    for block in blocks[2:]:  # the first two are the install commands
        if block.language in ("bash", "sh", "shell", "console"):
            found += console_commands(block) if block.language == "console" else shell_commands(block)
    for text, line in readme_inline_commands():
        found.append(Command(tuple(shlex.split(text)), text, README.name, line))
    unique, seen = [], set()
    for c in found:
        if not is_synopsis(c.argv) and c.text not in seen:
            seen.add(c.text)
            unique.append(c)
    return unique


def test_readme_install_block_runs_what_ci_runs():
    """The README's second block (install with the test extra, run the tests) is the command of `.ci/run`."""
    blocks = readme_blocks()
    assert len(blocks) >= 2 and blocks[1].language == "bash", "the README's second block is the test install"
    readme_command = blocks[1].text.strip()
    ci_lines = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert readme_command in ci_lines, f"`.ci/run` does not run the README's test command\n  {readme_command}"


def test_readme_python_blocks_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    blocks = [b for b in readme_blocks() if b.language == "python"]
    assert blocks, "the README has no Python example"
    for block in blocks:
        namespace: dict = {"__name__": "__readme__"}
        exec(compile(block.text, f"README.md:{block.line}", "exec"), namespace)
    # the example writes the standard figures: they must be there
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == \
        ["energy.png", "moment.png", "shapes.png", "snapshots.png"]


def test_readme_ring_file_is_valid(tmp_path):
    """The README's ring file (JSON) is accepted by its reader, as the symmetric stadium it describes."""
    from ringfold.ring_file import read_ring_file

    ring_json = [b for b in readme_blocks() if b.language == "json"]
    assert ring_json, "the README has no ring file example"
    (tmp_path / "my_ring.json").write_text(ring_json[0].text)
    ring = read_ring_file(tmp_path / "my_ring.json")
    assert json.loads(ring_json[0].text)["name"] == "stadium" and ring.symmetric


def test_readme_study_file_is_valid(tmp_path):
    """The README's study file (TOML) is accepted by :func:`ringfold.studies.load_study_spec`."""
    from ringfold.studies import load_study_spec

    study_toml = [b for b in readme_blocks() if b.language == "toml"]
    assert study_toml, "the README has no study file example"
    (tmp_path / "my_rings.toml").write_text(study_toml[0].text)
    study = load_study_spec(tmp_path / "my_rings.toml")
    assert study.name == "mine" and len(study.cases) >= 3
    # the default models: rod and full ring where the rod applies, the full ring elsewhere
    assert {c.label: c.models for c in study.cases}["2-layer 4-gon c = -1"] == (Model.DER,)


@pytest.mark.parametrize("command", _readme_commands(), ids=lambda c: c.text)
def test_readme_command(command, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    blocks = readme_blocks()
    # the files its commands name: the ring file and the study file shown in the README
    (tmp_path / "my_ring.json").write_text(next(b for b in blocks if b.language == "json").text)
    (tmp_path / "my_rings.toml").write_text(next(b for b in blocks if b.language == "toml").text)
    check_command(command, page=README.name)


# --- the documentation pages -------------------------------------------------------------

_DOCTEST_FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _page_items(path: Path) -> list[tuple[int, str, object]]:
    """(line, kind, payload) of a page's runnable items, in page order."""
    text = path.read_text()
    items: list[tuple[int, str, object]] = []
    examples = doctest.DocTestParser().get_examples(text)
    for ex in examples:
        items.append((ex.lineno + 1, "doctest", ex))
    for block in rst_blocks(path):
        if block.caption and block.language in ("json", "toml", "yaml"):
            items.append((block.line, "file", block))
        elif block.language == "python":
            items.append((block.line, "python", block))
        elif block.language == "console":
            items += [(c.line, "command", c) for c in console_commands(block)]
        elif block.language in ("bash", "sh", "shell"):
            items += [(c.line, "command", c) for c in shell_commands(block)]
    files = [it for it in items if it[1] == "file"]
    return files + sorted((it for it in items if it[1] != "file"), key=lambda it: it[0])


def _pages_with_items() -> list[Path]:
    return [p for p in rst_files() if any(kind != "file" for _, kind, _ in _page_items(p))]


def test_the_pages_have_examples():
    """The extraction finds the pages' examples (a guard against a parser that silently finds nothing)."""
    names = {str(p.relative_to(ROOT / "docs")) for p in _pages_with_items()}
    assert {"quickstart.rst", "theory/conventions.rst", "howto/fold.rst", "howto/sweep.rst"} <= names
    kinds = {kind for p in _pages_with_items() for _, kind, _ in _page_items(p)}
    assert kinds == {"doctest", "python", "command", "file"}


@pytest.mark.parametrize("page", _pages_with_items(), ids=lambda p: str(p.relative_to(ROOT / "docs")))
def test_page_examples(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    name = str(page.relative_to(ROOT / "docs"))
    namespace: dict = {"__name__": "__docs_" + re.sub(r"\W", "_", name) + "__"}
    runner = doctest.DocTestRunner(optionflags=_DOCTEST_FLAGS)
    pending: list[doctest.Example] = []

    def flush():
        if pending:
            test = doctest.DocTest(list(pending), namespace, name, str(page), pending[0].lineno, None)
            out: list[str] = []
            result = runner.run(test, out=out.append, clear_globs=False)
            namespace.update(test.globs)  # DocTest works on a copy: later blocks use what it made
            assert result.failed == 0, f"{name}: a >>> example no longer gives what the page shows:\n" + "".join(out)
            pending.clear()

    for line, kind, item in _page_items(page):
        if kind != "doctest":
            flush()
        if kind == "doctest":
            pending.append(item)
        elif kind == "file":
            (tmp_path / item.caption).write_text(item.text)
        elif kind == "python":
            exec(compile(item.text, f"{name}:{line}", "exec"), namespace)
        elif kind == "command":
            check_command(item, page=name)
    flush()
