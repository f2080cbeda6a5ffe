"""The README's numbers are those of the results/ files it cites, and results/ is not stale: P1
and P2 solve today as results/peers.json recorded (regenerate with the commands the README
names: `planner bench solve`, `planner bench peers`)."""

from __future__ import annotations

import json
import re

import pytest
from support import ROOT

import planner

README = (ROOT / "README.md").read_text()
RESULTS = ROOT / "results"
NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _section(text: str, title: str) -> str:
    start = text.index(f"## {title}")
    end = text.find("\n## ", start + 3)
    return text[start:end if end > 0 else None]


def _rows(text: str) -> list[str]:
    """The data rows of the markdown tables in a text (no header separators)."""
    lines = [line.strip() for line in text.splitlines() if line.strip().startswith("|")]
    return [line for line in lines if not set(line) <= set("|-: ")]


def _numbers(text: str) -> set[str]:
    return set(NUMBER.findall(text))


def test_results_tables_are_rows_of_the_results_files():
    """The headline and solve-time tables: every row, verbatim, a row of COMPARISON.md or
    BENCHMARKS.md."""
    cited = set((RESULTS / "COMPARISON.md").read_text().splitlines()) | \
        set((RESULTS / "BENCHMARKS.md").read_text().splitlines())
    rows = _rows(_section(README, "Results"))
    assert len(rows) > 20
    for row in rows:
        assert row in cited, row


def test_the_real_robot_and_sweep_tables_are_rows_of_the_results_files():
    """The real robots' solve times (BENCHMARKS.md) and the sweep rates (SWEEPS.md)."""
    benchmarks = set((RESULTS / "BENCHMARKS.md").read_text().splitlines())
    real = _rows(README[README.index("### Real robots"):README.index("## Symbolic dynamics")])
    assert len(real) >= 8
    for row in real:
        assert row in benchmarks, row
    sweeps = set((RESULTS / "SWEEPS.md").read_text().splitlines())
    rows = _rows(_section(README, "Sweeps"))
    assert len(rows) >= 2
    for row in rows:
        assert row in sweeps, row


def test_the_worked_example_is_an_excerpt_of_the_comparison():
    example = README[README.index("planner compare problems/flexible_base/flexible_2r.yaml "
                                  "--animate"):]
    block = example[example.index("```\n", example.index("```") + 3) + 4:]
    block = block[:block.index("```")]
    comparison = (RESULTS / "COMPARISON.md").read_text()
    section = comparison[comparison.index("## flexible_2r\n"):]
    section = section[:section.index("\n## ")]
    assert _numbers(block) and _numbers(block) <= _numbers(section), \
        _numbers(block) - _numbers(section)


def _peer_rows() -> dict[tuple[str, str], str]:
    """(problem, tool) -> the row of results/PEERS.md."""
    text = (RESULTS / "PEERS.md").read_text()
    out = {}
    for label in ("P1", "P2", "P3"):
        if f"## {label}:" not in text:
            continue
        section = _section(text, f"{label}:")
        for row in _rows(section)[1:]:
            out[(label, row.strip("|").split("|")[0].strip())] = row
    return out


def test_the_peer_table_numbers_are_those_of_peers_md():
    rows = _rows(_section(README, "Against Crocoddyl and Drake"))[1:]
    peers = _peer_rows()
    assert rows
    for row in rows:
        problem, tool = (cell.strip() for cell in row.strip("|").split("|")[:2])
        matches = [r for (label, name), r in peers.items()
                   if label == problem and name.startswith(tool.split(" (")[0].split(",")[0])]
        assert matches, row
        numbers = _numbers(" ".join(row.strip("|").split("|")[2:]))
        assert any(numbers <= _numbers(match) for match in matches), row


def test_the_hpipm_numbers_are_those_of_hpipm_md():
    """The Limits bullet's HPIPM sentence (``planner bench hpipm``)."""
    start = README.index("HPIPM (inside an SQP) is not built")
    sentence = README[start:README.index("per iteration.", start)]
    numbers = _numbers(sentence)
    assert len(numbers) >= 4
    assert numbers <= _numbers((RESULTS / "HPIPM.md").read_text()), \
        numbers - _numbers((RESULTS / "HPIPM.md").read_text())


@pytest.mark.parametrize("label, case", [("P1", "problems/benchmarks/p1_planar_3r.yaml"),
                                         ("P2", "problems/benchmarks/p2_flexible_2r.yaml")])
def test_p1_and_p2_solve_as_results_recorded(label, case):
    """planner solve of the reference problems today: the status, grid, iterations and J
    (1e-6) that results/peers.json recorded for planner's first solve."""
    recorded = json.loads((RESULTS / "peers.json").read_text())["problems"][label]["planner"]
    first = recorded["first"]
    plan = planner.solve(ROOT / case, quiet=True)
    assert plan.status == first["status"]
    assert plan.transcription.intervals == first["intervals"]
    assert plan.iterations == first["iterations"]
    assert plan.objective["total"] == pytest.approx(first["objective"], rel=1e-6)
