"""The README's Python examples run as written, and its commands name real options."""

from __future__ import annotations

import os
import re

from support import ROOT

from planner.cli import build_parser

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


def test_commands_in_the_readme_parse():
    parser = build_parser()
    for line in re.findall(r"^planner (\w+[^\n]*)$", README, flags=re.M):
        words = line.split("#")[0].split()
        if any(w.startswith("[") or w.isupper() or "|" in w for w in words):
            continue  # a synopsis line, not a command
        parser.parse_args(words)  # exits (SystemExit) on an unknown option
