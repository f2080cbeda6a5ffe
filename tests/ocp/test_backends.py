"""The structure-exploiting backend against IPOPT on the same NLP, and its options."""

from __future__ import annotations

import pytest
from support import PROBLEMS

import planner
from planner.case import load_case
from planner.cli import main
from planner.errors import InputError
from planner.ocp.warm_start import initial_guess

LIBRARY = sorted(p.relative_to(PROBLEMS).as_posix() for p in PROBLEMS.glob("*/*.yaml")
                 if p.parent.name != "sweeps")
# where fatrop does not meet the contract (measured; strict: a case that starts passing fails
# here, to be moved out of the list)
FATROP_FAILS = {
    "flexible_base/flexible_2r_reactionless.yaml": "a near-flat objective (IPOPT's J 5.5e-9): "
                                                   "fatrop regularizes its Hessian from the 5th "
                                                   "iteration on and stops at an acceptable "
                                                   "point after ~94, J 6.4e-9 (18% above)",
    "real/panda_spacecraft.yaml": "fatrop ends in another local optimum, 11% below IPOPT's "
                                  "(J 0.1499 against 0.1680), which verifies on its first grid",
}
NOT_STAGED = {  # what the stage form refuses, with the words of its error
    "flexible_base/flexible_2r_free_time.yaml": "fixed duration",
    "macro_mini/macro_mini.yaml": "secondary",  # not plannable by any backend
}


def _solve(case, backend: str) -> dict:
    problem = planner.build(case, backend=backend)
    nlp = problem.nlp
    guess = initial_guess(nlp, problem.problem, problem.problem.settings.warm_start, {})
    return nlp.solve(guess.pop("w"), problem.problem, quiet=True)


@pytest.mark.parametrize("path", [
    pytest.param(p, marks=pytest.mark.xfail(strict=True, raises=AssertionError,
                                            reason=FATROP_FAILS[p]))
    if p in FATROP_FAILS else p for p in LIBRARY if p not in NOT_STAGED])
def test_fatrop_finds_ipopts_optimum_on_every_library_case(path):
    """The same NLP (the stage form), the same warm start, the case's first grid: fatrop's J
    equals IPOPT's to 1e-6 relative or 1e-12 absolute (measured: 2e-14 to 1.2e-5 relative at
    fatrop's tol 1e-8, 2e-14 to 3e-7 at its default 1e-10)."""
    case = load_case(PROBLEMS / path)
    reference, fatrop = _solve(case, "ipopt"), _solve(case, "fatrop")
    assert reference["stats"]["return_status"] == "Solve_Succeeded"
    assert fatrop["stats"]["backend"] == "fatrop"
    assert abs(fatrop["f"] - reference["f"]) <= max(1e-6 * abs(reference["f"]), 1e-12)
    assert fatrop["stats"]["return_status"] == "Solve_Succeeded"


@pytest.mark.parametrize("path", sorted(NOT_STAGED))
def test_cases_the_stage_form_cannot_take_are_refused(path):
    with pytest.raises(InputError, match=NOT_STAGED[path]):
        planner.build(PROBLEMS / path, backend="fatrop")


def test_the_plan_says_which_backend_ran(tmp_path, capsys):
    """`--set solver.backend=fatrop` plans through fatrop, verified by the same replay; the
    summary and solution.json name the backend."""
    code = main(["solve", str(PROBLEMS / "benchmarks/p2_flexible_2r.yaml"), "--out",
                 str(tmp_path), "--set", "solver.backend=fatrop"])
    out = capsys.readouterr().out
    assert code == 0 and "optimal (fatrop: Solve_Succeeded" in out
    import json

    solution = json.loads(next(tmp_path.rglob("solution.json")).read_text())
    assert solution["backend"] == "fatrop" and solution["status"] == "optimal"


@pytest.mark.parametrize("settings, field", [
    ({"backend": "fatrop", "ipopt": {"tol": 1e-6}}, "solver.ipopt"),
    ({"fatrop": {"tol": 1e-6}}, "solver.fatrop"),
])
def test_options_for_a_backend_not_selected_are_bad_input(tmp_path, capsys, settings, field):
    text = (PROBLEMS / "benchmarks/p2_flexible_2r.yaml").read_text()
    lines = [f"  {key}: {value}" for key, value in settings.items()]
    path = tmp_path / "case.yaml"
    path.write_text(text.replace("../../models", str(PROBLEMS.parent / "models"))
                    + "solver:\n" + "\n".join(lines) + "\n")
    code = main(["solve", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and field in err[0], err


@pytest.mark.parametrize("options, words", [({"no_such_option": 1}, "not supported"),
                                            ({"tol_acceptable": "tight"}, "positive"),
                                            ({"tolerance": "tight"}, "type mismatch"),
                                            ({"mu_init": -1.0}, "positive"),
                                            ({"max_iter": "many"}, "whole number")])
def test_options_fatrop_rejects_are_bad_input(options, words):
    """Through the API as in a case file: one line naming solver.fatrop (fatrop itself hangs
    on a negative mu_init; a value of the wrong type is its own refusal)."""
    with pytest.raises(InputError, match=words) as error:
        problem = planner.build(PROBLEMS / "benchmarks/p2_flexible_2r.yaml", backend="fatrop",
                                fatrop=options)
        problem.solve()
    assert error.value.field.startswith("solver.fatrop")


def test_options_for_the_other_backend_are_refused_through_the_api():
    path = PROBLEMS / "benchmarks/p2_flexible_2r.yaml"
    with pytest.raises(InputError) as error:
        planner.build(path, backend="fatrop", ipopt={"tol": 1e-6})
    assert error.value.field == "solver.ipopt"
    with pytest.raises(InputError) as error:
        planner.build(path, fatrop={"tol": 1e-6})
    assert error.value.field == "solver.fatrop"


@pytest.mark.parametrize("options, status, plan_status", [
    ({"max_iter": 3}, "Maximum_Iterations_Exceeded", "failed"),
    ({"max_iter": 0}, "Maximum_Iterations_Exceeded", "failed"),
    # a tolerance never reached, the acceptable level at once: IPOPT's word, and the gate
    ({"tol": 1e-30, "tol_acceptable": 1e-6, "acceptable_iter": 1},
     "Solved_To_Acceptable_Level", "acceptable"),
])
def test_fatrops_own_return_flag_is_the_plans_status(options, status, plan_status):
    """fatrop's return flag (not CasADi's success bit) names the stop; an unconverged solve is
    not optimal (the CLI's exit 3), an acceptable one goes through the gate."""
    problem = planner.build(PROBLEMS / "benchmarks/p2_flexible_2r.yaml", backend="fatrop",
                            fatrop=options)
    plan = problem.solve()
    assert plan.ipopt_status == status and plan.status == plan_status
