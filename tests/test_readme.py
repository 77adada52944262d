"""The README's code blocks run as written (#20): every ``python`` block in a fresh interpreter, and every
``$ blink ...`` line of the ``console`` blocks, whose printed lines must match what blink prints now."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LONG = {"sample"}
"""Subcommands whose README lines run for minutes or need a cluster: only their options are checked (``--help``
after the line's own options: click refuses an unknown option or a bad value before it prints help)."""
NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _blocks(language: str) -> list[tuple[str, int, str]]:
    """(file name, first line, code) of every fenced block of ``language``."""
    found = []
    for path in DOCS:
        lines = path.read_text().splitlines()
        start = None
        for i, line in enumerate(lines):
            if start is None and line.strip() == f"```{language}":
                start = i + 1
            elif start is not None and line.strip() == "```":
                found.append((path.name, start + 1, "\n".join(lines[start:i])))
                start = None
    return found


def _commands() -> list[tuple[str, int, str, list[str]]]:
    """(file, line, command, the output lines shown under it up to '...' or the next command)."""
    out = []
    for name, first, code in _blocks("console"):
        for k, line in enumerate(code.splitlines()):
            if line.startswith("$ "):
                out.append((name, first + k, line[2:].split("  #")[0].strip(), []))
            elif out and line.strip() and line.strip() != "...":
                out[-1][3].append(line)
    return out


def _same_line(shown: str, printed: str) -> bool:
    """Same words, and numbers equal to the shown precision (the last shown digit may differ by one)."""
    if NUMBER.sub("#", shown).split() != NUMBER.sub("#", printed).split():
        return False
    for a, b in zip(NUMBER.findall(shown), NUMBER.findall(printed)):
        digits = len(a.split("e")[0].split(".")[1]) if "." in a else 0
        exponent = int(a.split("e")[1]) if "e" in a else 0
        if abs(float(a) - float(b)) > 1.01 * 10.0 ** (exponent - digits):
            return False
    return True


def test_the_readme_has_blocks_to_check():
    assert len(_blocks("python")) >= 4 and len(_commands()) >= 6


@pytest.mark.parametrize("where, code", [(f"{n}:{line}", code) for n, line, code in _blocks("python")])
def test_python_blocks_run_as_written(where, code, tmp_path):
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, f"{where}:\n{res.stderr[-2000:]}"


@pytest.mark.parametrize("where, command, shown",
                         [(f"{n}:{line}", cmd, shown) for n, line, cmd, shown in _commands()])
def test_console_lines_run_and_print_what_the_readme_shows(where, command, shown, tmp_path):
    argv = shlex.split(command)
    assert argv[0] == "blink", where
    argv = [str(ROOT / a) if "/" in a and (ROOT / a).exists() else a for a in argv]  # repository paths, from its root
    if argv[1] in LONG:
        argv.append("--help")
    blink = Path(sys.executable).with_name("blink")
    res = subprocess.run([str(blink), *argv[1:]], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, f"{where}: {command}\n{res.stderr[-2000:]}"
    printed = res.stdout.splitlines()
    for line in shown:
        assert any(_same_line(line, p) for p in printed), f"{where}: {command}: no printed line like {line!r}"
