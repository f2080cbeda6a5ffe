"""The C compile of the per-point derivatives: cached by content, and off a first solve's
critical path (compiled in the background, swapped into a built problem when it is ready)."""

from __future__ import annotations

import os
import time

import casadi as ca
import numpy as np
import pytest
from support import ROOT

from planner import codegen
from planner.ocp import derivatives, pipeline
from planner.ocp.pipeline import build

FLEXIBLE_2R = ROOT / "problems/flexible_base/flexible_2r.yaml"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path))
    return tmp_path


def _eventually(condition, timeout: float = 120.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.2)
    return condition()


def test_a_built_problem_swaps_in_the_background_compile(cache, monkeypatch):
    """``auto`` on an uncached set (P2's, small: below COMPILE_ABOVE), background allowed: the
    build queues the compile, the first solve runs interpreted and starts it as it ends (a
    detached process); the next solve of the same built problem runs compiled, to the same
    plan (round-off apart), and a new build finds the library at once."""
    monkeypatch.setenv("PLANNER_BACKGROUND_COMPILE", "1")
    problem = build(FLEXIBLE_2R)
    assert sum(f.n_instructions() for f in problem.nlp._parts["functions"]) \
        < derivatives.COMPILE_ABOVE
    assert not problem.nlp.compiled
    pending = problem.nlp._pending
    assert pending and not any(codegen.is_pending(lib) or lib.exists() for lib in pending)
    first = problem.solve()
    assert not first.solver_stats["compiled"]
    assert all(codegen.is_pending(lib) or lib.exists() for lib in pending)
    assert _eventually(lambda: all(lib.exists() for lib in pending))
    assert _eventually(lambda: not list(cache.rglob("*.pending")))
    second = problem.solve()
    assert second.solver_stats["compiled"] and problem.build_count == 1
    assert first.status == second.status == "optimal"
    assert second.iterations == first.iterations
    # compiled and interpreted evaluations differ in the last bits only
    assert second.objective["total"] == pytest.approx(first.objective["total"], rel=1e-9)
    assert np.allclose(second.trajectory.pos, first.trajectory.pos, rtol=0, atol=1e-9)
    again = build(FLEXIBLE_2R)
    assert again.nlp.compiled and again.nlp._pending is None


def test_the_background_compile_starts_after_the_last_grid_is_solved(cache, monkeypatch):
    """With ``intervals: auto`` refining (two grids here), the compile queued by the first
    build starts once, after every grid's solve and replay: beside them it would slow them
    (``codegen.compile_later``)."""
    monkeypatch.setenv("PLANNER_BACKGROUND_COMPILE", "1")
    events = []
    solve_once = pipeline.solve_once

    def recorded_solve(*args, **kwargs):
        events.append("solve")
        plan = solve_once(*args, **kwargs)
        events.append("solved")
        return plan

    def recorded_compile(functions, flags=codegen.FLAGS):
        events.append("compile")
        return [codegen.library_path(f, flags) for f in functions]

    monkeypatch.setattr(pipeline, "solve_once", recorded_solve)
    monkeypatch.setattr(codegen, "compile_in_background", recorded_compile)
    plan = pipeline.solve(ROOT / "problems/free_joint/free_joint_3r.yaml",
                          quiet=True)
    assert len(plan.attempts) == 2
    assert events == ["solve", "solved", "solve", "solved", "compile"]
    codegen.start_queued()  # nothing left in the queue
    assert events[-1] == "compile" and events.count("compile") == 1


def test_nothing_runs_in_the_background_under_ci(cache, monkeypatch):
    monkeypatch.delenv("PLANNER_BACKGROUND_COMPILE", raising=False)
    monkeypatch.setenv("CI", "true")
    assert not codegen.background_allowed()
    small = build(FLEXIBLE_2R)  # interpreted, nothing compiled
    assert not small.nlp.compiled and small.nlp._pending is None
    monkeypatch.setattr(derivatives, "COMPILE_ABOVE", 0)
    problem = build(FLEXIBLE_2R)  # large: compiled now, as before
    assert problem.nlp.compiled and problem.nlp._pending is None
    assert not list(cache.rglob("*.pending"))
    monkeypatch.setenv("PLANNER_BACKGROUND_COMPILE", "1")
    assert codegen.background_allowed()
    monkeypatch.setenv("PLANNER_BACKGROUND_COMPILE", "0")
    monkeypatch.delenv("CI")
    assert not codegen.background_allowed()


def _function(name: str) -> ca.Function:
    x = ca.SX.sym("x", 3)
    return ca.Function(name, [x], [ca.sin(x) * x[0] + 1.0])


def test_a_failed_background_compile_says_why_and_is_not_retried(cache, monkeypatch):
    monkeypatch.setenv("CC", "false")  # a compiler that always fails
    function = _function("fails_to_compile")
    [library] = codegen.compile_in_background([function])
    failed = codegen.failed_path(library)
    assert _eventually(failed.exists)
    assert "failed" in failed.read_text()
    assert _eventually(lambda: not codegen.pending_path(library).exists())
    assert not library.exists()
    codegen.compile_in_background([function])
    assert not codegen.pending_path(library).exists()  # not started again


def test_a_stale_pending_marker_does_not_block_a_compile(cache):
    function = _function("stale_marker")
    library = codegen.library_path(function)
    marker = codegen.pending_path(library)
    marker.write_text("from a process that died")
    assert codegen.is_pending(library)
    old = time.time() - codegen.PENDING_TTL_S - 1.0
    os.utime(marker, (old, old))
    assert not codegen.is_pending(library)
    codegen.compile_in_background([function])
    assert _eventually(library.exists)
    x = np.array([0.3, -0.2, 1.1])
    compiled = ca.external(function.name(), str(library))
    assert np.allclose(np.array(compiled(x)), np.array(function(x)), rtol=0, atol=1e-15)


def test_derived_functions_are_keyed_by_their_source_and_recipe(cache):
    """The per-point derivatives are keyed by the small function they are derived from and the
    code deriving them (``codegen.derived``), not by their own serialization: the same source
    and recipe give the same function (built twice from separately loaded systems: equal
    serializations), so the same key; another system or another recipe, another key."""
    from planner.case import load_case
    from planner.model.urdf import build_system
    from planner.ocp.points import PointFunctions

    def hessian(path):
        system = build_system(load_case(path))
        return PointFunctions(system).point_hessian(False)  # not the per-system cache

    one, two = hessian(FLEXIBLE_2R), hessian(FLEXIBLE_2R)
    assert one is not two and one.serialize() == two.serialize()
    assert codegen.library_path(one) == codegen.library_path(two)
    assert codegen.fingerprint(one) != codegen.serialized(one)  # not its own serialization
    other = hessian(ROOT / "problems/free_floating/planar_3r.yaml")
    assert codegen.library_path(other) != codegen.library_path(one)
    source = PointFunctions(build_system(load_case(FLEXIBLE_2R))).constraint(False)
    renamed = codegen.derived(ca.Function("point_hessian", [ca.SX.sym("x")], [0]), source,
                              "another recipe")
    assert codegen.library_path(renamed) != codegen.library_path(one)
    plain = ca.Function("point_hessian", [ca.SX.sym("x")], [1])
    assert codegen.fingerprint(plain) == plain.serialize()
