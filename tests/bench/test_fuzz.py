"""Fuzzed case files: every case of problems/ mutated (planner/bench/fuzz.py, driven here by
hypothesis) through ``validate`` and ``analyze`` in process: exit 0 with a quiet stderr or 2
with one line naming the file, never 1 (an exception), never a traceback."""

from __future__ import annotations

import random
import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support import ROOT

from planner.bench import fuzz
from planner.case import case_files
from planner.cli import main

LIBRARY = fuzz.seeds(ROOT)
VOCABULARY = fuzz.vocabulary(ROOT, LIBRARY)
EXAMPLES_PER_CASE = 15  # x 21 cases: 315 examples


def test_every_case_is_a_seed():
    assert len(LIBRARY) == len(case_files(ROOT / "problems")) == 21
    assert EXAMPLES_PER_CASE * len(LIBRARY) >= 300


@pytest.mark.parametrize("seed", LIBRARY, ids=[s.relative.stem for s in LIBRARY])
def test_a_mutated_case_exits_0_or_2_in_one_line(seed, tmp_path):
    @settings(max_examples=EXAMPLES_PER_CASE, derandomize=True, deadline=None, database=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(rng=st.randoms(use_true_random=False))
    def check(rng):
        text = fuzz.mutate(seed, rng, VOCABULARY)
        for outcome in fuzz.run_case(main, text, seed.relative, tmp_path):
            assert outcome.violation is None, (outcome.verb, outcome.violation, text,
                                               outcome.traceback or outcome.stderr)

    check()


def test_the_property_can_fail(tmp_path):
    path = tmp_path / "case.yaml"
    one = f"planner: error: {path}: task.start: expected 2 values\n"
    assert fuzz.violation(2, one, path, None) is None
    assert fuzz.violation(0, "", path, None) is None
    assert fuzz.violation(1, "", path, "Traceback ...\nKeyError: 'x'\n") == "exit 1: KeyError: 'x'"
    assert fuzz.violation(3, "", path, None) == "exit 3"
    assert "2 lines" in fuzz.violation(2, one + "RuntimeWarning: overflow\n", path, None)
    assert "without the file" in fuzz.violation(2, "planner: error: x: y\n", path, None)
    assert "exit 0 with stderr" in fuzz.violation(0, "warning\n", path, None)

    def broken(argv):
        raise KeyError(argv[0])

    outcome = fuzz.run_verb(broken, "validate", path)
    assert (outcome.code, outcome.violation) == (1, "exit 1: KeyError: 'validate'")


def test_the_mutations_cover_the_kinds_of_bad_input():
    """Over 400 seeded mutations (deep nesting is the rarest: 3 in 400 of the 21 seeds, 2 in
    300): NaN, inf, huge and tiny numbers, empty lists, unicode, deep nesting, unknown keys, a
    truncated text, each several times."""
    texts = [fuzz.mutate(LIBRARY[i % len(LIBRARY)], random.Random(i), VOCABULARY)
             for i in range(400)]
    patterns = {"nan": r"\.nan", "inf": r"\.inf", "huge": r"e\+30\d|\d{100}", "tiny": r"e-3\d\d",
                "empty list": r": \[\]", "unicode": r"[^\x00-\x7f]|\\[uUx]",
                "deep nesting": r"\[{100}", "alias": r"\*loop", "truncated": r"[^\n]\Z"}
    for kind, pattern in patterns.items():
        hits = sum(bool(re.search(pattern, t)) for t in texts)
        assert hits >= 3, (kind, hits)


def test_bench_fuzz_writes_its_report(tmp_path, capsys):
    path = fuzz.run(main, out_dir=tmp_path, cases=17, seed=3, root=ROOT)
    text = path.read_text()
    assert "`planner bench fuzz --cases 17 --seed 3`" in text
    assert "**0 violations**" in text
    rows = re.findall(r"^\| (validate|analyze) \| (\d+) \| (\d+) \| (\d+) \| (\d+) \|$", text,
                      flags=re.M)
    assert [r[0] for r in rows] == ["validate", "analyze"]
    assert all(sum(map(int, r[1:])) == 17 and r[2] == "0" for r in rows)
    assert "| field | errors |" in text


PLANAR = ROOT / "models/planar_3r_satellite.urdf"
# what the fuzz found, fixed at its cause: (case text, exit code of validate, analyze, words)
FOUND = [
    # PyYAML's reader recursed once per level: RecursionError (exit 1)
    ("model: " + "[" * 1000 + "]" * 1000 + "\n", 2, 2, "nested too deeply for the YAML reader"),
    # a key with a line break made the one-line error two lines
    (f'model: {{urdf: {PLANAR}, "end\\neffector": tip}}\n', 2, 2,
     r"model.end\neffector: unknown key"),
    # an inertia near the float's range overflowed the check (accepted, with a warning)
    (f"model: {{urdf: {PLANAR}, base: {{type: free}}, end_effector: tip,\n"
     "  payload: {mass: 5.0, inertia: [0.02, 0.02, 1.7e+308]}}\n", 2, 2,
     "model.payload.inertia: inertia violates the triangle inequality"),
    # passive_start: equilibrium without passive coordinates: max() of an empty step (exit 1)
    (f"model: {{urdf: {PLANAR}, end_effector: tip}}\n"
     "task: {start: [0, 0, 0], goal: [0.1, 0.1, 0.1], passive_start: equilibrium}\n", 0, 0, ""),
    # gravity near the float's range: the equilibrium's Newton step met inf (LinAlgError)
    (f"model: {{urdf: {ROOT / 'models/long_reach_6r.urdf'}, base: {{type: flexible, "
     "stiffness: 1.0e+4}, gravity: [0, 0, -1.7e+308]}\n"
     "task: {start: [0, 0, 0, 0, 0, 0], goal: [0.1, 0, 0, 0, 0, 0], "
     "passive_start: equilibrium}\n", 2, 0,
     "task.passive_start: no static equilibrium can be computed"),
    # PyYAML's constructors raised ValueError and KeyError, not YAMLError, for a scalar that
    # does not fit its type: an explicit tag, a date that is no date
    ("model: {urdf: !!int 1e3}\n", 2, 2, "not valid YAML at line 1, column 15: '1e3' is not a "
                                          "valid int"),
    ("name: 2001-13-45\nmodel: {urdf: x}\n", 2, 2, "'2001-13-45' is not a valid timestamp"),
    ("model: {urdf: !!bool maybe}\n", 2, 2, "'maybe' is not a valid bool"),
    # a byte that is not UTF-8: UnicodeDecodeError
    (f"model: {{urdf: {PLANAR}}}\nname: caf{fuzz.BAD_BYTE}\n", 2, 2,
     "not UTF-8 text (byte 0xff at offset"),
    # a URDF name longer than the file system's limit: OSError from Path.is_file
    (f"model: {{urdf: {'1' * 400}`}}\n", 2, 2,
     "model.urdf: the path cannot be looked up (File name too long)"),
]


@pytest.mark.parametrize("text, validate, analyze, words", FOUND,
                         ids=["deep", "newline-key", "huge-inertia", "equilibrium-m0",
                              "huge-gravity", "int-tag", "bad-date", "bool-tag", "not-utf8",
                              "long-name"])
def test_what_the_fuzz_found(tmp_path, text, validate, analyze, words):
    relative = fuzz.Path("case.yaml")
    outcomes = fuzz.run_case(main, text, relative, tmp_path)
    assert [(o.verb, o.code) for o in outcomes] == [("validate", validate), ("analyze", analyze)]
    for outcome in outcomes:
        assert outcome.violation is None, (outcome.verb, outcome.violation, outcome.traceback)
        assert words in outcome.stderr or outcome.code == 0


def test_bench_fuzz_needs_a_case(capsys):
    assert main(["bench", "fuzz", "--cases", "0"]) == 2
    assert capsys.readouterr().err == "planner: error: --cases: must be at least 1\n"


def test_a_case_path_too_long_to_look_up(capsys):
    name = "x" * 300 + ".yaml"
    assert main(["validate", name]) == 2
    assert capsys.readouterr().err == (f"planner: error: {name}: the path cannot be looked up "
                                       "(File name too long)\n")
