"""The README's Python examples run as written, and its commands name real options."""

from __future__ import annotations

import os
import re

from support import ROOT

from planner.cli import build_parser, join_vector_options

README = (ROOT / "README.md").read_text()


def test_python_examples_run():
    blocks = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    assert blocks
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        for block in blocks:
            exec(compile(block, "README.md", "exec"), {})
    finally:
        os.chdir(cwd)


def _subcommands(parser):
    action = next(a for a in parser._actions if a.dest == "command")
    return action.choices


def test_commands_in_the_readme_parse():
    parser = build_parser()
    for line in re.findall(r"^planner (\w+[^\n]*)$", README, flags=re.M):
        words = line.split("#")[0].split()
        if any(w.startswith("[") or w.isupper() or "|" in w for w in words):
            continue  # a synopsis line, checked below
        parser.parse_args(join_vector_options(words))  # SystemExit on an unknown option


def test_synopsis_options_exist():
    """Every --option of the README's command synopsis is an option of that subcommand."""
    commands = _subcommands(build_parser())
    synopsis = re.search(r"```\nplanner --version\n(.*?)```", README, flags=re.S).group(1)
    current = None
    for line in synopsis.splitlines():
        words = line.split()
        if words and words[0] == "planner":
            current = commands[words[1]]
        known = {s for a in current._actions for s in a.option_strings}
        for option in re.findall(r"--[a-z][a-z-]*", line):
            assert option in known, (line, option)
