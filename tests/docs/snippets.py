"""Code examples of the README and of the documentation pages, as data for the tests.

Reads the fenced blocks of ``README.md`` and the ``code-block`` directives and ``>>>``
examples of ``docs/**/*.rst``, and tells commands (``ringfold ...`` lines) from synopses
(usage lines with placeholders such as ``[--out DIR]`` or ``STORE``).
"""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
DOCS = ROOT / "docs"


@dataclass(frozen=True)
class Block:
    """One code block: its language, text, caption (a file name, if any) and place."""

    language: str
    text: str
    source: str
    line: int
    caption: str = ""


def readme_blocks(path: Path = README) -> list[Block]:
    """The fenced blocks of a Markdown file, in order."""
    text = path.read_text()
    blocks = []
    for m in re.finditer(r"^```([\w+-]*)[^\n]*\n(.*?)^```", text, flags=re.S | re.M):
        blocks.append(Block(m.group(1).lower(), m.group(2), path.name, text[:m.start()].count("\n") + 1))
    return blocks


def readme_inline_commands(path: Path = README) -> list[tuple[str, int]]:
    """``ringfold ...`` code spans in the README's prose (outside fenced blocks), with their line."""
    text = path.read_text()
    prose = re.sub(r"^```.*?^```", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S | re.M)
    found = []
    for m in re.finditer(r"`(ringfold [^`]+)`", prose):
        found.append((m.group(1).strip(), prose[:m.start()].count("\n") + 1))
    return found


def rst_files() -> list[Path]:
    """The documentation's own pages (generated sources excluded)."""
    skip = ("_build", "auto_examples", "generated", "_templates")
    return sorted(p for p in DOCS.rglob("*.rst")
                  if not any(part in skip for part in p.relative_to(DOCS).parts)
                  and p.name != "sg_execution_times.rst")


def rst_blocks(path: Path) -> list[Block]:
    """The ``.. code-block::`` directives of a reST page, in order."""
    lines = path.read_text().splitlines()
    blocks = []
    i = 0
    while i < len(lines):
        m = re.match(r"^(\s*)\.\. code-block::\s*(\S*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        indent, language, start = len(m.group(1)), m.group(2).lower(), i + 1
        i += 1
        caption = ""
        while i < len(lines) and re.match(r"^\s+:[\w-]+:", lines[i]):  # directive options
            opt = re.match(r"^\s+:caption:\s*(.*)$", lines[i])
            if opt:
                caption = opt.group(1).strip()
            i += 1
        body = []
        while i < len(lines) and (not lines[i].strip() or len(lines[i]) - len(lines[i].lstrip()) > indent):
            body.append(lines[i])
            i += 1
        while body and not body[-1].strip():
            body.pop()
        width = min((len(b) - len(b.lstrip()) for b in body if b.strip()), default=0)
        text = "\n".join(b[width:] for b in body).strip("\n") + "\n"
        blocks.append(Block(language, text, str(path.relative_to(DOCS)), start, caption))
    return blocks


@dataclass(frozen=True)
class Command:
    """A ``ringfold`` command line of a block, with the output lines shown after it."""

    argv: tuple[str, ...]
    text: str
    source: str
    line: int
    expected_output: tuple[str, ...] = ()


def console_commands(block: Block) -> list[Command]:
    """``$ ringfold ...`` lines of a console block and the output lines that follow each."""
    commands: list[Command] = []
    current = None
    output: list[str] = []
    for k, line in enumerate(block.text.splitlines()):
        if line.startswith("$ "):
            if current:
                commands.append(Command(*current, tuple(output)))
            output = []
            text = line[2:].strip()
            current = (tuple(shlex.split(text)), text, block.source, block.line + k) if text.startswith("ringfold ") \
                else None
        elif current is not None and line.strip():
            output.append(line.strip())
    if current:
        commands.append(Command(*current, tuple(output)))
    return commands


def shell_commands(block: Block) -> list[Command]:
    """``ringfold ...`` command lines of a bash/shell block (comments stripped)."""
    found = []
    for k, line in enumerate(block.text.splitlines()):
        argv = shlex.split(line, comments=True)
        if argv[:1] == ["ringfold"]:
            found.append(Command(tuple(argv), " ".join(argv), block.source, block.line + k))
    return found


_PLACEHOLDER = re.compile(r"[A-Z][A-Z0-9_]*([./|=:-][A-Za-z0-9_.]*)*")


def is_synopsis(argv: tuple[str, ...]) -> bool:
    """A usage line with placeholders (``[--out DIR]``, ``STORE``, ``c1,c2,...``), not a command."""
    for token in argv[1:]:
        if any(ch in token for ch in "[]|<>") or "..." in token:
            return True
        if not token.startswith("-") and _PLACEHOLDER.fullmatch(token) and any(c.isalpha() for c in token):
            return True
    return False
