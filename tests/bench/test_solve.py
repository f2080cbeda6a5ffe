"""``planner bench solve`` helpers (the benchmark itself is run by hand, never timed in tests)."""

from __future__ import annotations

import pytest
from support import PROBLEMS

from planner.bench.solve import ablation, markdown


def test_ablation_solves_each_variant_that_applies():
    flexible = ablation(PROBLEMS / "flexible_base/flexible_2r.yaml")
    assert set(flexible["variants"]) == {"default", "monotone barrier", "IPOPT's own start",
                                         "MUMPS's scaling", "MUMPS's ordering", "fatrop backend"}
    entry = ablation(PROBLEMS / "free_floating/planar_3r_reactionless.yaml")
    variants = entry["variants"]
    assert set(variants) == {"default", "velocity defects", "monotone barrier", "IPOPT's own start",
                             "MUMPS's scaling", "MUMPS's ordering", "fatrop backend"}
    assert all(v["status"] == "optimal" for v in variants.values())
    scaled = variants["MUMPS's scaling"]  # the same iterates, another linear-solver scaling
    assert scaled["iterations"] == variants["default"]["iterations"]
    assert scaled["objective"] == pytest.approx(variants["default"]["objective"], rel=1e-9)
    ordered = variants["MUMPS's ordering"]  # the same iterates, another pivot order
    assert ordered["iterations"] == variants["default"]["iterations"]
    assert ordered["objective"] == pytest.approx(variants["default"]["objective"], rel=1e-9)
    fatrop = variants["fatrop backend"]  # the same optimum through the other solver
    assert fatrop["objective"] == pytest.approx(variants["default"]["objective"], rel=1e-6)
    free = ablation(PROBLEMS / "flexible_base/flexible_2r_free_time.yaml")["variants"]
    assert "fixed duration" in free["fatrop backend"]["refused"]
    assert variants["default"]["replay_deviation"] < variants["velocity defects"][
        "replay_deviation"]
    results = {"machine": {k: "?" for k in ("date", "cpu", "cores", "python", "casadi",
                                            "pinocchio", "planner")},
               "cases": {}, "ablation": {"planar_3r_reactionless": entry}, "sweep": []}
    text = markdown(results, quick=True)
    assert "| planar_3r_reactionless | 52 | velocity defects |" in text


def test_the_per_iteration_profile_splits_each_backends_time():
    """Each backend's time per iteration split into parts that add up to its total (IPOPT's
    from its timing statistics, fatrop's from its own), both in the report's table."""
    from planner.bench.solve import PROFILE_ITERATIONS, _profile_section, iteration_profile

    grids = []
    for backend in ("ipopt", "fatrop"):
        g = iteration_profile(PROBLEMS / "benchmarks/p2_flexible_2r.yaml", [], 25, backend)
        ms = g["ms"]
        assert g["backend"] == backend and 1 <= g["iterations"] <= PROFILE_ITERATIONS + 1
        assert all(v >= 0.0 for v in ms.values()) and ms["total"] > 0.0
        parts = sum(ms[k] for k in ("factorization", "back-solves", "analysis", "callbacks",
                                    "rest"))
        assert parts == pytest.approx(ms["total"], rel=1e-9)  # nothing clipped
        grids.append(g)
    lines = _profile_section({"profiles": {"P2": {"case": "p2.yaml", "overrides": [],
                                                  "grids": grids}}})
    assert any(line.startswith("| P2 | ipopt | 25 |") for line in lines)
    assert any(line.startswith("| P2 | fatrop | 25 |") for line in lines)


def test_the_profile_judges_linearity_by_the_cost_per_interval():
    """Linear in N = the cost per interval never rises above ``LINEAR_RISE`` times its least
    on the smaller grids: an affine cost (falling per interval) passes, a quadratic one does
    not."""
    from planner.bench.solve import _profile_section

    def grid(N, total):
        return {"backend": "ipopt", "intervals": N, "variables": 1, "constraints": 1,
                "iterations": 10, "ms": {"total": total, "factorization": 0.0,
                                         "back-solves": 0.0, "analysis": 0.0, "callbacks": 0.0,
                                         "rest": total}}

    Ns = (25, 50, 100, 200, 400, 800)
    affine = [grid(N, 0.1 * N + 5.0) for N in Ns]  # per interval 0.30 .. 0.11: falls
    quadratic = [grid(N, 1e-3 * N * N) for N in Ns]  # per interval rises x32
    lines = _profile_section({"profiles": {
        "A": {"case": "a.yaml", "overrides": [], "grids": affine},
        "Q": {"case": "q.yaml", "overrides": [], "grids": quadratic}}})
    verdicts = {line.split(" ")[1]: line.rsplit(": ", 1)[1] for line in lines
                if line.startswith("- ")}
    assert verdicts == {"A": "met.", "Q": "**missed**."}
