"""``planner bench fuzz``: mutated case files through ``validate`` and ``analyze``, in process.

Every case of ``problems/`` is a seed. A mutation changes one to three places of its parsed
YAML (a value replaced by a number of another size or sign, NaN, inf, another type, a word of
the case language, unicode, an empty or deeply nested container, a value from another case; a
key deleted, renamed or added; a list emptied, shortened or grown) and sometimes the text
itself (truncated, a character inserted, a deep flow nesting, a self-referencing alias). The
URDF path is made absolute first, so that the case still finds its URDF unless a mutation
targets it. The mutated text is written under the seed's own relative path and run through
the command line's ``main`` (``planner.cli.main``, passed in): the property is exit 0 with
nothing on stderr or 2 with exactly one line naming the file; never 1 (an exception escaping
``main``: a traceback on the command line).

The generator draws only from a ``random.Random``: the property-based test drives it with
hypothesis's (shrinkable) randoms, the benchmark with a seeded one per case.
"""

from __future__ import annotations

import contextlib
import copy
import io
import math
import random
import re
import time
import traceback
import warnings
import xml.etree.ElementTree as ET
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from planner.case import case_files, parse_yaml
from planner.interrupts import temporary_directory, write_text

Main = Callable[[list[str]], int]  # the command line's entry point, planner.cli.main

VERBS = ("validate", "analyze")
WORDS = ("none", "urdf", "equilibrium", "free", "flexible", "fixed", "planar", "spatial",
         "auto", "velocity", "acceleration", "hermite-simpson", "trapezoidal", "reactionless",
         "linear", "full", "attitude", "structured", "casadi", "x", "y", "z", "yaw", "pitch",
         "roll", "tip", "base_yaw", "base_x", "1.0", "nan", "-inf", "1e-3", "yes", "")
NUMBERS = (0, 1, -1, 2, 0.5, -0.0, 1e-300, 5e-324, -5e-324, 1e-12, 1e12, 1e300, 1.7e308,
           -1.7e308, 2**31, 2**63, 10**30, 10**400, -(10**400), math.nan, math.inf, -math.inf,
           math.pi, 3.1416, 5000, 5001, 1)
EXTREMES = (math.nan, math.inf, -math.inf, 1.7e308, -1.7e308, 5e-324, 10**400)
UNICODE = ("é", "ß", "Ω", "—", "\u200b", "\u202e", "日本", "🤖", "\t", "\n", "\x00", "\x7f",
           "\\", '"', "'", ":", "#", "- ", "{", "[", "&", "*", "!", "%", "@", "`", "|", ">")
DEEP = "__FUZZ_DEEP__"


@dataclass(frozen=True)
class Seed:
    """A case of the library: its path relative to the root and its data (URDF path made
    absolute, so that a copy written anywhere still finds it)."""

    relative: Path
    data: Any


@dataclass
class Vocabulary:
    """What mutations draw their words, keys and subtrees from."""

    keys: list[str]
    strings: list[str]
    subtrees: list[Any]
    by_path: dict[tuple, list[Any]]  # the seeds' values by where they live (``_shape``)


def seeds(root: Path) -> list[Seed]:
    """Every case file of ``root/problems``, parsed, its ``model.urdf`` made absolute."""
    out = []
    for path in case_files(root / "problems"):
        data = parse_yaml(path.read_text())
        if "urdf" in data["model"]:  # not for a robot by name (model.robot)
            data["model"]["urdf"] = str((path.parent / data["model"]["urdf"]).resolve())
        if "package_dirs" in data["model"]:
            data["model"]["package_dirs"] = [str((path.parent / d).resolve())
                                             for d in data["model"]["package_dirs"]]
        out.append(Seed(path.relative_to(root), data))
    return out


def vocabulary(root: Path, library: list[Seed]) -> Vocabulary:
    """Keys, strings and subtrees of every seed, the URDFs' joint and link names and paths."""
    keys, strings, subtrees, by_path = set(), set(WORDS), [], {}
    for seed in library:
        for path, node in _nodes(seed.data)[1:]:
            by_path.setdefault(_shape(path), []).append(node)
            if isinstance(path[-1], str):
                keys.add(path[-1])
            if isinstance(node, str):
                strings.add(node)
            else:
                subtrees.append(node)
    for urdf in sorted((root / "models").glob("*.urdf")):
        strings.add(str(urdf.resolve()))
        for element in ET.parse(urdf).getroot():
            if element.tag in ("joint", "link") and element.get("name"):
                strings.add(element.get("name"))
    return Vocabulary(sorted(keys), sorted(strings), subtrees, by_path)


def _nodes(data: Any, path: tuple = ()) -> list[tuple[tuple, Any]]:
    """Every (path, node) of a parsed YAML tree, the root first."""
    out = [(path, data)]
    if isinstance(data, dict):
        for key, value in data.items():
            out += _nodes(value, (*path, key))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            out += _nodes(value, (*path, i))
    return out


def _text(rng: random.Random) -> str:
    """A short string of case words and awkward characters."""
    parts = [rng.choice(UNICODE + WORDS) for _ in range(rng.randint(1, 4))]
    return "".join(parts)


def value(rng: random.Random, vocab: Vocabulary, depth: int = 0) -> Any:
    """A value of any kind the case language has (and some it has not)."""
    kind = rng.randrange(12 if depth < 2 else 7)
    if kind <= 1:
        return rng.choice(NUMBERS)
    if kind == 2:
        return rng.choice(vocab.strings)
    if kind == 3:
        return rng.choice([None, True, False, _text(rng)])
    if kind == 4:
        return rng.uniform(-10, 10) * 10.0 ** rng.randint(-8, 8)
    if kind == 5:
        return copy.deepcopy(rng.choice(vocab.subtrees))
    if kind == 6:
        return rng.choice([[], {}, [[]], DEEP, DEEP])
    if kind <= 8:
        return [value(rng, vocab, depth + 1) for _ in range(rng.randint(0, 7))]
    if kind == 9:
        return [rng.choice(NUMBERS[:12]) for _ in range(rng.randint(0, 7))]
    return {_key(rng, vocab): value(rng, vocab, depth + 1) for _ in range(rng.randint(0, 3))}


def _key(rng: random.Random, vocab: Vocabulary) -> Any:
    kind = rng.randrange(6)
    if kind <= 2:
        return rng.choice(vocab.keys)
    if kind == 3:
        return rng.choice(vocab.keys) + _text(rng)
    if kind == 4:
        return rng.choice(vocab.strings)
    return rng.choice([0, 1, -1, 1.5, None, True, _text(rng)])


def _number(rng: random.Random, number: Any) -> Any:
    """A number scaled, negated, nudged or retyped."""
    try:
        return _changed_number(rng, number)
    except OverflowError:  # an int beyond float's range, scaled by a float
        return number


def _changed_number(rng: random.Random, number: Any) -> Any:
    kind = rng.choice([0, 1, 1, 1, 2, 3, 4, 5])
    if kind == 0:
        return -number
    if kind == 1:
        return number * rng.choice([0, 1e-300, 1e-9, 1e9, 1e300, 1e308, 10.0])
    if kind == 2:
        return number + rng.choice([1e-12, -1e-12, 1, -1, 1e-300])
    if kind == 3:
        return str(number)
    if kind == 4:
        return int(number) if math.isfinite(number) else number
    return [number]


def _parent(data: Any, path: tuple) -> Any:
    node = data
    for part in path[:-1]:
        node = node[part]
    return node


def _replace(data: Any, path: tuple, new: Any) -> Any:
    """``data`` with the node at ``path`` replaced (the root itself when ``path`` is empty)."""
    if not path:
        return new
    _parent(data, path)[path[-1]] = new
    return data


def mutate_tree(data: Any, rng: random.Random, vocab: Vocabulary) -> Any:
    """One mutation at a random place of the tree (which may replace the tree itself)."""
    nodes = _nodes(data)
    kind = rng.choice([0, 1, 1, 1, 2, 2, 2, 3, 4, 5, 6, 6, 7, 8, 8, 9])
    eligible = [(path, node) for path, node in nodes
                if _applies(kind, path, node, data, vocab)]
    if not eligible:
        kind, eligible = 0, nodes
    path, node = rng.choice(eligible)
    if kind == 1:
        return _replace(data, path, _number(rng, node))
    if kind == 2:
        return _replace(data, path, copy.deepcopy(rng.choice(vocab.by_path[_shape(path)])))
    if kind == 3:
        del _parent(data, path)[path[-1]]
    elif kind == 4:
        parent = _parent(data, path)
        parent[_key(rng, vocab)] = parent.pop(path[-1])
    elif kind == 5:
        node[_key(rng, vocab)] = value(rng, vocab)
    elif kind == 6:
        return _replace(data, path, _changed_list(rng, vocab, node))
    elif kind == 7:
        return _replace(data, path, rng.choice([[node], {_key(rng, vocab): node}]))
    elif kind == 8:
        return _replace(data, path, rng.choice(EXTREMES if rng.random() < 0.5 else NUMBERS))
    else:
        return _replace(data, path, value(rng, vocab))
    return data


def _applies(kind: int, path: tuple, node: Any, data: Any, vocab: Vocabulary) -> bool:
    """Whether mutation ``kind`` applies at this node (see ``mutate_tree``)."""
    in_dict = bool(path) and isinstance(_parent(data, path), dict)
    return {1: isinstance(node, (int, float)) and not isinstance(node, bool),
            2: bool(path) and _shape(path) in vocab.by_path,
            3: in_dict, 4: in_dict, 5: isinstance(node, dict), 6: isinstance(node, list),
            8: not isinstance(node, (dict, list))}.get(kind, True)


def _shape(path: tuple) -> tuple:
    """A node's path with list indices as '#': where the same kind of value lives."""
    return tuple("#" if isinstance(p, int) else p for p in path)


def _changed_list(rng: random.Random, vocab: Vocabulary, node: list) -> list:
    """A list emptied, shortened, grown, duplicated or with one element replaced."""
    kind = rng.randrange(5)
    if kind == 0 or not node:
        return [] if node else [value(rng, vocab)]
    if kind == 1:
        return node[:rng.randrange(len(node))]
    if kind == 2:
        return [*node, rng.choice([*node, value(rng, vocab)])]
    if kind == 3:
        return node * rng.randint(2, 3)
    out = list(node)
    out[rng.randrange(len(out))] = value(rng, vocab)
    return out


def mutate_text(text: str, rng: random.Random) -> str:
    """The YAML text itself: deep nesting in place of the marker, and sometimes truncated, a
    character or a byte that is not UTF-8 inserted, a value written in YAML's other notations
    (tags, dates, hex, merge keys), a self-referencing alias, or no mapping at all."""
    while DEEP in text:
        depth = rng.choice([3, 30, 100, 400, 1000])  # PyYAML scans deep flow nesting in O(depth^2)
        nested = "[" * depth + "]" * depth if rng.random() < 0.7 else \
            "{a: " * depth + "1" + "}" * depth
        text = text.replace(f"'{DEEP}'", nested, 1).replace(DEEP, nested, 1)
    kind = rng.randrange(24)
    if kind == 0 and text:
        return text[:rng.randrange(len(text))]
    if kind == 1:
        at = rng.randrange(len(text) + 1)
        return text[:at] + rng.choice([*UNICODE, BAD_BYTE]) + text[at:]
    if kind == 2:
        return re.sub(r"^(\w+):", r"\1: &loop [*loop]\n_\1:", text, count=1, flags=re.M)
    if kind == 3:
        return rng.choice(["", "~", "[]", "42", "model", "\ufeffmodel: {}", "---\n---\n"])
    if kind <= 6:
        lines = text.splitlines(keepends=True)
        values = [i for i, line in enumerate(lines) if re.match(r"^\s*[\w-]+: \S", line)]
        if values:
            i = rng.choice(values)
            lines[i] = lines[i].split(": ", 1)[0] + ": " + rng.choice(NOTATIONS) + "\n"
            return "".join(lines)
    return text


# YAML's other ways of writing a value: tags, dates, sets, binary, hex, octal, merge keys
NOTATIONS = ("2001-12-14", "2001-12-14t21:59:43.10-05:00", "!!binary aGVsbG8=", "!!set {a, b}",
             "!!python/name:os.system", "!!float 1", "!!int 1e3", "!!str 1.0", "0x1F", "0o17",
             "1_000", ".NaN", "+.inf", "-.Inf", "~", "yes", "off", "{<<: {a: 1}}", "!foo 1",
             "[1, 2", "*undefined", "|\n  text", "'unterminated", "1e", "+1", "0b101", "1:20")
BAD_BYTE = "\udcff"  # written with surrogateescape: the byte 0xff, not UTF-8


def mutate(seed: Seed, rng: random.Random, vocab: Vocabulary) -> str:
    """A mutated copy of a seed, as YAML text."""
    data = copy.deepcopy(seed.data)
    for _ in range(rng.choice([1, 1, 1, 2, 2, 3])):
        data = mutate_tree(data, rng, vocab)
    text = yaml.safe_dump(data, allow_unicode=rng.random() < 0.5, sort_keys=False,
                          default_flow_style=rng.choice([False, None]))
    return mutate_text(text, rng)


@dataclass
class Outcome:
    """One verb on one mutated case: its exit code, its stderr, and what broke the property."""

    verb: str
    code: int
    stderr: str
    violation: str | None = None
    traceback: str | None = None


def run_verb(main: Main, verb: str, path: Path) -> Outcome:
    """``planner VERB PATH`` in process. An exception escaping ``main`` is what the command
    line shows as a traceback and exit 1; warnings are shown as the command line would."""
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err):
        warnings.simplefilter("always")
        try:
            code = main([verb, str(path)])
        except Exception:
            code, trace = 1, traceback.format_exc()
        else:
            trace = None
    stderr = err.getvalue() + "".join(
        warnings.formatwarning(w.message, w.category, w.filename, w.lineno) for w in caught)
    return Outcome(verb, code, stderr, violation(code, stderr, path, trace), trace)


def violation(code: int, stderr: str, path: Path, trace: str | None) -> str | None:
    """What breaks the property: exit 0 with a quiet stderr, or 2 with one line naming the
    file; anything else (an exception: exit 1) is a violation."""
    if trace is not None or code not in (0, 2):
        return f"exit {code}" + (f": {trace.strip().splitlines()[-1]}" if trace else "")
    if "Traceback" in stderr:
        return "a traceback on stderr"
    if code == 0 and stderr:
        return f"exit 0 with stderr: {stderr.strip().splitlines()[0]}"
    if code == 2 and (stderr.count("\n") != 1 or not stderr.endswith("\n")):
        return f"exit 2 with {stderr.count(chr(10))} lines on stderr"
    if code == 2 and not stderr.startswith(f"planner: error: {path}"):
        return "exit 2 without the file: " + stderr.strip()
    return None


def error_field(stderr: str, path: Path, words: set[str]) -> str:
    """The field an exit-2 error names ('(none)' when it names none), list indices as N and
    parts that are not in ``words`` (keys a mutation made up) as '?'."""
    text = stderr.strip().removeprefix("planner: error: ").removeprefix(f"{path}: ")
    head, sep, _ = text.partition(": ")
    if not sep or re.search(r"\s", head):
        return "(none)"
    return ".".join("N" if part.isdigit() else part if part in words else "?"
                    for part in head.split("."))


def run_case(main: Main, text: str, relative: Path, directory: Path) -> list[Outcome]:
    """Write a mutated case under ``directory`` at its seed's relative path; run every verb."""
    path = directory / relative
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(text.encode("utf-8", "surrogateescape"))
    return [run_verb(main, verb, path) for verb in VERBS]


@dataclass
class Report:
    """What a fuzz run saw: exit codes by verb, the fields the errors named, the violations."""

    cases: int
    seed: int
    seconds: float = 0.0
    codes: Counter = field(default_factory=Counter)  # (verb, exit code) -> count
    fields: Counter = field(default_factory=Counter)  # field of an exit-2 error -> count
    failures: list[dict] = field(default_factory=list)


def fuzz(main: Main, cases: int, seed: int, root: Path, directory: Path,
         progress: bool = False) -> Report:
    """``cases`` mutated cases, round robin over the seeds; case i is drawn from
    ``random.Random(f"{seed}:{i}")``, so that any one can be rebuilt alone."""
    library = seeds(root)
    vocab = vocabulary(root, library)
    words = {*vocab.keys, *vocab.strings}
    report, start = Report(cases, seed), time.perf_counter()
    for i in range(cases):
        origin = library[i % len(library)]
        text = mutate(origin, random.Random(f"{seed}:{i}"), vocab)
        for outcome in run_case(main, text, origin.relative, directory):
            report.codes[(outcome.verb, outcome.code)] += 1
            if outcome.code == 2:
                report.fields[error_field(outcome.stderr, directory / origin.relative,
                                          words)] += 1
            if outcome.violation:
                report.failures.append({"case": i, "seed": str(origin.relative), "text": text,
                                        "verb": outcome.verb, "violation": outcome.violation,
                                        "traceback": outcome.traceback or outcome.stderr})
        if progress and (i + 1) % 500 == 0:
            print(f"{i + 1} cases, {time.perf_counter() - start:.0f} s, "
                  f"{len(report.failures)} violations", flush=True)
    report.seconds = time.perf_counter() - start
    return report


def markdown(report: Report, machine: dict) -> str:
    """``results/FUZZ.md``."""
    lines = [
        "# Fuzzed case files", "",
        f"Generated by `planner bench fuzz --cases {report.cases} --seed {report.seed}` on "
        f"{machine['host']} ({machine['cpu']}, {machine['cores']} cores), Python "
        f"{machine['python']}, planner {machine['planner']}, casadi {machine['casadi']}, "
        f"pinocchio {machine['pinocchio']}, {machine['date']}.", "",
        "Every case of `problems/`, mutated in turn (`planner/bench/fuzz.py`: values, types, "
        "keys, NaN and inf, huge and tiny numbers, empty lists, unicode, deep nesting, the "
        "text itself), through `planner validate` and `planner analyze` in one process "
        "(`planner.cli.main`). The property: exit 0 or 2, never 1 (no exception), exactly one "
        "line on stderr naming the file for 2, nothing on stderr for 0.", "",
        f"{report.cases} cases in {report.seconds:.0f} s "
        f"({1e3 * report.seconds / max(report.cases, 1):.1f} ms per case, both verbs); "
        f"**{len(report.failures)} violations**.", "",
        "| verb | exit 0 | exit 1 | exit 2 | other |", "|---|---|---|---|---|"]
    for verb in VERBS:
        counts = {code: n for (v, code), n in report.codes.items() if v == verb}
        other = sum(n for code, n in counts.items() if code not in (0, 1, 2))
        lines.append(f"| {verb} | {counts.get(0, 0)} | {counts.get(1, 0)} | "
                     f"{counts.get(2, 0)} | {other} |")
    lines += ["", "## Violations", ""]
    for failure in report.failures or []:
        lines += [f"- case {failure['case']} (from `{failure['seed']}`), `{failure['verb']}`: "
                  f"{failure['violation']}", "", "```yaml", failure["text"].rstrip()[:4000],
                  "```", "", "```", failure["traceback"].rstrip()[-4000:], "```", ""]
    if not report.failures:
        lines += ["None.", ""]
    return "\n".join(lines + _field_table(report))


def _field_table(report: Report, often: int = 10) -> list[str]:
    """Every field the exit-2 errors named: a table of the frequent ones, a list of the rest."""
    frequent = [(name, n) for name, n in report.fields.most_common() if n >= often]
    rare = sorted(name for name, n in report.fields.items() if n < often)
    lines = ["## Fields named by the exit-2 errors", "",
             f"{len(report.fields)} distinct fields (list indices as `N`; keys and names that "
             "are no word of the case language or the URDFs, made up by a mutation, as `?`).", "",
             "| field | errors |", "|---|---|"]
    lines += [f"| `{name}` | {count} |" for name, count in frequent]
    if rare:
        lines += ["", f"Named by fewer than {often} errors each ({len(rare)} fields): "
                  + ", ".join(f"`{name}`" for name in rare) + "."]
    return [*lines, ""]


def run(main: Main, out_dir: str | Path = "results", cases: int = 10000, seed: int = 1,
        root: Path | None = None) -> Path:
    """``planner bench fuzz``: write ``FUZZ.md`` into ``out_dir`` (``main``: the command line
    under test, given by the command line itself, which this layer does not import)."""
    from planner.bench.common import machine

    root = Path(root or Path.cwd())
    with temporary_directory() as directory:
        report = fuzz(main, cases, seed, root, Path(directory), progress=True)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "FUZZ.md"
    write_text(path, markdown(report, machine()))
    print(f"{cases} cases, {len(report.failures)} violations; wrote {path}")
    return path
