"""The transcribed NLP's solver settings, measured on what IPOPT reports (never on time)."""

from __future__ import annotations

import re

import pytest
from support import PROBLEMS

import planner
from planner.case import load_case

P2 = PROBLEMS / "benchmarks/p2_flexible_2r.yaml"
FACTOR = re.compile(r"Number of doubles for MUMPS to hold factorization \(INFO\(9\)\) = (\d+)")
ORDER = re.compile(r"MUMPS used permuting_scaling (\d+) and pivot_order (\d+)")


def _factor(intervals: int, tmp_path, **ipopt) -> tuple[int, tuple[int, int]]:
    """MUMPS's factor size (doubles) and its (scaling, ordering) on P2's first iteration."""
    log = tmp_path / f"ipopt_{intervals}_{len(ipopt)}.txt"
    case = load_case(P2, overrides=[f"transcription.intervals={intervals}"])
    planner.build(case, ipopt={"output_file": str(log), "file_print_level": 7, "max_iter": 1,
                               **ipopt}).solve()
    text = log.read_text()
    return int(FACTOR.search(text).group(1)), tuple(map(int, ORDER.search(text).groups()))


def test_the_kkt_factor_grows_linearly_with_the_intervals(tmp_path):
    """The default ordering (QAMD, no MUMPS scaling) keeps the factor of the banded KKT
    system linear in N: x8 intervals, x8 (+-5%) factor. MUMPS's automatic choice (METIS on the
    larger grid) is what the default replaces: its factor grows x11.6 (measured)."""
    small, order = _factor(50, tmp_path)
    large, _ = _factor(400, tmp_path)
    assert order == (0, 6)
    assert large / small == pytest.approx(8.0, rel=0.05)
    auto_small, _ = _factor(50, tmp_path, mumps_pivot_order=7)
    auto_large, (_, auto_order) = _factor(400, tmp_path, mumps_pivot_order=7)
    assert auto_order != 6 and auto_large / auto_small > 1.2 * large / small
