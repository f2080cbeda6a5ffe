"""The solver's BLAS threads (``planner.ocp.derivatives.solver_blas_threads``): one during a
solve whose per-point derivatives run interpreted on both cores, the default otherwise and
after it, and a value the user set is kept. Each case runs in a fresh process."""

import json
import os
import subprocess
import sys
from pathlib import Path

import casadi as ca
import pytest

ROOT = Path(__file__).resolve().parents[2]
CASE = ROOT / "problems" / "free_floating" / "planar_3r.yaml"

SCRIPT = """
import json, sys
from planner.case import load_case
from planner.ocp import derivatives as dv, nlp as N, pipeline
if sys.argv[2] == "serial":
    dv.use_threads(1)
library, seen, real = dv._solver_blas(), [], N.CollocationNLP._solver

def spy(self, *args, **kwargs):  # the BLAS threads while IPOPT runs
    solver = real(self, *args, **kwargs)
    def call(**inputs):
        seen.append(library.openblas_get_num_threads())
        return solver(**inputs)
    call.stats = solver.stats
    return call

N.CollocationNLP._solver = spy
problem = pipeline.Problem(load_case(sys.argv[1], overrides=["solver.compile=false"]))
before = library.openblas_get_num_threads()
plan = problem.solve()
copies = {line.split()[-1] for line in open("/proc/self/maps") if "tp-openblas" in line}
print(json.dumps({"before": before, "during": seen, "after": library.openblas_get_num_threads(),
                  "copies": len(copies), "status": plan.status,
                  "interpreted_on_threads": problem.nlp._interpreted_on_threads}))
"""

pytestmark = [
    pytest.mark.skipif(not (Path(ca.__file__).parent / "libcasadi-tp-openblas.so.0").exists()
                       or not Path("/proc/self/maps").exists(),
                       reason="no OpenBLAS in CasADi's wheel, or no /proc here"),
    pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core: no threads")]


def _run(mode: str, tmp_path, **env) -> dict:
    environment = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    environment.update(PLANNER_CACHE=str(tmp_path), **env)
    out = subprocess.run([sys.executable, "-c", SCRIPT, str(CASE), mode], capture_output=True,
                         text=True, env=environment, cwd=ROOT, check=True)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["copies"] == 1  # the library asked is the one IPOPT's MUMPS calls
    assert result["status"] == "optimal"
    return result


def test_an_interpreted_solve_on_both_cores_runs_its_blas_on_one_thread(tmp_path):
    result = _run("threads", tmp_path)
    assert result["interpreted_on_threads"] is True
    assert result["before"] > 1 and result["after"] == result["before"]
    assert result["during"] == [1]


def test_serial_maps_keep_the_blas_default(tmp_path):
    result = _run("serial", tmp_path)
    assert result["interpreted_on_threads"] is False
    assert result["during"] == [result["before"]] and result["before"] > 1


def test_a_thread_count_the_user_set_is_kept(tmp_path):
    result = _run("threads", tmp_path, OPENBLAS_NUM_THREADS="2")
    assert result["during"] == [2] and result["after"] == 2
