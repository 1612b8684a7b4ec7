"""What a user reads: help texts, messages and file attributes name facts, never the development SPEC.

The technical specification the package was built from is not installed with it, so a
"SPEC 6" or "../shared/SPEC.md" in a help text, an error, a report caption or a file
attribute points nowhere. Developer docstrings of internal modules may cite it (they are
read next to it); what reaches a user may not.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import click
import pytest

import ringfold
from ringfold.cli import main

#: A reference to the development specification ("SPEC 6", "SPEC section 3", "SPEC.md"),
#: not an identifier that merely contains the letters (``SPEC_SINGLE_LAYER_CASES``).
SPEC_REFERENCE = re.compile(r"\bSPEC\b|SPEC\.md")

PACKAGE = Path(ringfold.__file__).parent
README = Path(__file__).resolve().parents[2] / "README.md"


def _help_texts(command: click.Command, path: list[str]):
    ctx = click.Context(command, info_name=" ".join(path))
    yield " ".join(path), command.get_help(ctx)
    if isinstance(command, click.Group):
        for name in command.list_commands(ctx):
            yield from _help_texts(command.get_command(ctx, name), [*path, name])


def test_the_scan_finds_a_reference():
    # the pattern must catch what it is for, or the tests below prove nothing
    assert SPEC_REFERENCE.search("stars: the source study's values (SPEC 6).")
    assert SPEC_REFERENCE.search("see ../shared/SPEC.md")
    assert not SPEC_REFERENCE.search("SPEC_SINGLE_LAYER_CASES")


def test_help_texts_name_no_spec():
    texts = dict(_help_texts(main, ["ringfold"]))
    assert len(texts) >= 15  # every command and subcommand was rendered
    offending = {name: line.strip() for name, text in texts.items() for line in text.splitlines()
                 if SPEC_REFERENCE.search(line)}
    assert not offending, offending


def _docstring_nodes(tree: ast.AST) -> set[int]:
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                    and isinstance(first.value.value, str):
                out.add(id(first.value))
    return out


def test_strings_of_the_installed_package_name_no_spec():
    """Every string literal that is not a docstring (messages, captions, attributes, labels)
    and every packaged asset (the designer's page)."""
    offending = []
    sources = sorted(PACKAGE.rglob("*.py"))
    assert len(sources) > 50
    for path in sources:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        docs = _docstring_nodes(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs \
                    and SPEC_REFERENCE.search(node.value):
                offending.append(f"{path.relative_to(PACKAGE)}:{node.lineno}: {node.value[:80]!r}")
    for path in sorted(PACKAGE.rglob("*")):
        if path.suffix in {".html", ".js", ".css"} and SPEC_REFERENCE.search(path.read_text(encoding="utf-8")):
            offending.append(str(path.relative_to(PACKAGE)))
    assert not offending, "\n".join(offending)


@pytest.mark.skipif(not README.is_file(), reason="the README is read from a source checkout")
def test_readme_names_no_spec():
    lines = [f"{k}: {line}" for k, line in enumerate(README.read_text(encoding="utf-8").splitlines(), 1)
             if SPEC_REFERENCE.search(line)]
    assert not lines, "\n".join(lines)
