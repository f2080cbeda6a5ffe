"""``planner bench solve`` helpers (the benchmark itself is run by hand, never timed in tests)."""

from __future__ import annotations

import pytest
from support import PROBLEMS

from planner.bench.solve import ablation, markdown


def test_ablation_solves_each_variant_that_applies():
    flexible = ablation(PROBLEMS / "flexible_base/flexible_2r.yaml")
    assert set(flexible["variants"]) == {"default", "monotone barrier", "IPOPT's own start",
                                         "fatrop backend"}
    entry = ablation(PROBLEMS / "free_floating/planar_3r_reactionless.yaml")
    variants = entry["variants"]
    assert set(variants) == {"default", "velocity defects", "monotone barrier", "IPOPT's own start",
                             "fatrop backend"}
    assert all(v["status"] == "optimal" for v in variants.values())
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
    assert "| planar_3r_reactionless | 50 | velocity defects |" in text
