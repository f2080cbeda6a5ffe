"""Exact first and second derivatives of the collocation NLP, assembled from per-point functions.

The Lagrangian is a sum of per-point terms of ``z_j = A_j w`` plus a quadratic and a small
terminal part, so its constraint Jacobian and Hessian are ``J_j A_j`` and
``sum_j A_j^T H_j A_j``: the per-point Jacobians J_j and Hessians H_j (CasADi functions built
once per system, mapped over the points, compiled where that pays) scattered by constant sparse
matrices. No derivative of the whole expanded graph is generated.

The duration T is an NLP parameter (a built NLP is re-solved for other durations), and the
Hermite-Simpson midpoint states depend on h = T / N: ``A = A0 + T A1`` (``A0 + T A1 + T^2
A2`` in the stage form, whose midpoints read knot k+1 as F(x_k, u_k)). The scatter matrices
are therefore polynomials in T, ``S = S0 + T S1`` for the Jacobian and ``S0 + T S1 + T^2 S2``
for the Hessian (twice the degree of A), on one sparsity pattern; the linear defects' Jacobian
and the quadratic objective's Hessian are small SX functions of the parameters. Each matrix is
one ``Assembly``: every part's source values (per power of T) stacked, times one constant
matrix.
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

from planner import codegen
from planner.errors import InputError

COMPILE_ABOVE = 40_000  # instructions above which "auto" compiles in the foreground (no background)
THREADS = max(1, min(2, os.cpu_count() or 1))
THREADED_WORK = 100_000  # instructions per mapped call above which it runs on THREADS
COMPILED_SPEEDUP = 5.0  # compiled per-point derivatives over interpreted ones, at the least:
# 4.5x (P1 point_jacobian, 1.6 k instructions) to 15x (P3 point_hessian, 56 k), 101 points


def use_threads(count: int) -> None:
    """How many threads the mapped per-point functions of NLPs built from now on may use (1 in
    a sweep's worker processes: one solve per core)."""
    global THREADS
    THREADS = max(1, int(count))


def threaded(work: float, K: int) -> bool:
    """Whether a map of K points of ``work`` instructions each runs on THREADS threads."""
    return THREADS > 1 and work * K >= THREADED_WORK


def mapped(function: ca.Function, K: int, work: float | None = None) -> ca.Function:
    """``function`` over K points, on the machine's cores when the work pays for starting the
    threads (each call starts them: P2's per-point functions, 11-76 k instructions over the
    points, took 5 ms more per solve on two threads than on one). ``work``: the function's
    instructions when it cannot say (compiled), in interpreted-instruction equivalents."""
    if work is None:
        work = function.n_instructions()
    if threaded(work, K):
        return function.map(K, "thread", THREADS)
    return function.map(K)


@cache
def _solver_blas() -> ctypes.CDLL | None:
    """The OpenBLAS that CasADi's MUMPS (IPOPT's linear solver) calls, where it can be told its
    thread count; None elsewhere. The wheel ships three copies of it (.so, .so.0, .so.0.3,
    not links): the one IPOPT links is .so.0; loading another would start another library."""
    path = Path(ca.__file__).parent / "libcasadi-tp-openblas.so.0"
    try:
        library = ctypes.CDLL(str(path))
        library.openblas_get_num_threads.restype = ctypes.c_int
        library.openblas_set_num_threads.argtypes = [ctypes.c_int]
    except (OSError, AttributeError):  # not there, or not an OpenBLAS
        return None
    return library


@contextmanager
def solver_blas_threads(count: int | None) -> Iterator[None]:
    """The solver's BLAS on ``count`` threads inside the block (None, or a user's
    ``OPENBLAS_NUM_THREADS``: as it is). Where the per-point derivatives run interpreted on both
    cores (a first solve), OpenBLAS's workers, spinning for a while after each factorization,
    take a core from them: on one BLAS thread Panda's first-solve IPOPT went 1.97-2.07 ->
    1.74-1.80 s (three alternating runs; OPENBLAS_NUM_THREADS=1 for the whole process did the
    same), while its compiled repeats, whose maps are short, ran 6-9% slower (P1-P3 within
    noise): compiled solves keep the default."""
    library = _solver_blas() if count is not None and \
        "OPENBLAS_NUM_THREADS" not in os.environ else None
    if library is None:
        yield
        return
    before = library.openblas_get_num_threads()
    library.openblas_set_num_threads(count)
    try:
        yield
    finally:
        library.openblas_set_num_threads(before)


def maybe_compiled(functions: list[ca.Function], setting: bool | str, *, name: str, label: str,
                   quiet: bool) -> tuple[list[ca.Function], bool, list | None]:
    """The per-point derivative functions, compiled to C when asked (``compile: true``), or with
    ``auto`` when already cached (or large, where nothing may run in the background); whether
    they were; and, where ``auto`` left a set interpreted for now, the libraries a background
    compile is writing (None otherwise).

    ``auto`` on an uncached set compiles in the background where that is allowed
    (``codegen.background_allowed``): the first solve runs interpreted (P3: 25.6 ms per
    Hessian map against 2.1 ms compiled, ~0.6 s per solve, where the compile takes 6-12 s; P1:
    2.9 ms per Hessian against 0.9 ms, its solve 0.21 -> 0.17 s), and the next build, or the
    next solve of this one, uses the library. The compile starts when the first solve ends
    (``codegen.compile_later``): beside it, the solve itself would run 1.8x slower. Where
    nothing may run in the background (CI), a large set compiles in the foreground and a
    small one stays interpreted."""
    if setting is False:
        return functions, False, None
    if not codegen.compiler_available():
        if setting is True:
            raise InputError("no C compiler found (install gcc, or set CC)", file=label,
                             field="solver.compile")
        return functions, False, None
    large = sum(f.n_instructions() for f in functions) > COMPILE_ABOVE
    cached = all(map(codegen.is_cached, functions))
    if setting == "auto" and not cached:
        if not large and not codegen.background_allowed():
            return functions, False, None
        if codegen.background_allowed():
            failed = [codegen.failed_path(codegen.library_path(f)) for f in functions]
            failed = [path for path in failed if path.exists()]
            if failed:  # not retried on every run: say why, once per build
                if not quiet:
                    reason = failed[0].read_text().strip().splitlines()[0][:200]
                    print(f"planner: the background compile of {name}'s derivatives failed "
                          f"({reason}); interpreted (remove {failed[0]} to try again)",
                          file=sys.stderr, flush=True)
                return functions, False, None
            if not quiet and large:  # a small set runs fast enough interpreted: no news
                print(f"planner: the per-point derivatives of {name} run interpreted; they "
                      "compile in the background once this solve ends (cached in "
                      f"{codegen.cache_dir()})", file=sys.stderr, flush=True)
            return functions, False, codegen.compile_later(functions)
    if not cached and not quiet:
        print(f"planner: compiling the per-point derivatives of {name} with "
              f"{codegen.compiler()} (once; cached in {codegen.cache_dir()})",
              file=sys.stderr, flush=True)
    try:
        return codegen.compiled_many(list(functions)), True, None
    except (RuntimeError, OSError) as error:
        print(f"planner: compiling failed ({str(error).splitlines()[0]}); using the "
              "interpreted functions", file=sys.stderr)
        return functions, False, None


def loaded(functions: list[ca.Function], libraries: list) -> list[ca.Function] | None:
    """The compiled functions from ``libraries`` once they all exist, else None."""
    if not all(library.exists() for library in libraries):
        return None
    return [ca.external(f.name(), str(lib)) for f, lib in zip(functions, libraries,
                                                               strict=True)]


class PolynomialRows:
    """Row access (CSR arrays) to a sparse matrix whose nonzeros are polynomials in T:
    ``data[d]`` holds the coefficients of T^d on one common pattern."""

    def __init__(self, pattern: ca.Sparsity, coefficients: list[np.ndarray]) -> None:
        rows, cols = (np.array(v, dtype=np.int64) for v in pattern.get_triplet())
        order = np.lexsort((cols, rows))
        self.indices = cols[order]
        self.data = [np.asarray(c, dtype=float)[order] for c in coefficients]
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(rows,
                                                                 minlength=pattern.size1()))])
        self.shape = (pattern.size1(), pattern.size2())

    @classmethod
    def affine(cls, matrix: ca.SX, parameters: ca.SX, T: int | None) -> PolynomialRows:
        """A sparse SX matrix of the parameters that is affine in parameter ``T`` (an index, or
        None) and depends on no other, as A0 + T A1."""
        return cls.polynomial(matrix, parameters, T, 1)

    @classmethod
    def polynomial(cls, matrix: ca.SX, parameters: ca.SX, T: int | None,
                   degree: int = 2) -> PolynomialRows:
        """A sparse SX matrix of the parameters that is a polynomial of at most ``degree`` in
        parameter ``T`` (an index, or None) and depends on no other, as sum_d T^d A_d (the
        stage form's substituted knots bring h^2 into the Hermite-Simpson midpoints)."""
        function = ca.Function("A", [parameters], [matrix])
        n = parameters.shape[0]

        def at(t: float) -> np.ndarray:
            values = np.zeros(n)
            if T is not None:
                values[T] = t
            return np.array(function(values).nonzeros())

        samples = np.arange(degree + 2, dtype=float)  # one more than the fit needs: a check
        values = np.array([at(t) for t in samples])
        vandermonde = np.vander(samples[:-1], degree + 1, increasing=True)
        coefficients = np.linalg.solve(vandermonde, values[:-1])
        check = np.vander(samples[-1:], degree + 1, increasing=True) @ coefficients
        if not np.allclose(check[0], values[-1], rtol=1e-12, atol=1e-12):
            raise AssertionError(f"the point map is not a polynomial of degree {degree} in T")
        if T is None:
            coefficients[1:] = 0.0
        coefficients[np.abs(coefficients) < 1e-14 * max(1.0, np.abs(values).max())] = 0.0
        return cls(matrix.sparsity(), list(coefficients))

    def rows(self, first: int, last: int) -> PolynomialRows:
        """Rows first..last-1 (a new object on those rows only)."""
        start, end = self.indptr[first], self.indptr[last]
        out = object.__new__(PolynomialRows)
        out.indices = self.indices[start:end]
        out.data = [d[start:end] for d in self.data]
        out.indptr = self.indptr[first:last + 1] - start
        out.shape = (last - first, self.shape[1])
        return out

    @property
    def degree(self) -> int:
        return max((d for d, c in enumerate(self.data) if np.any(c)), default=0)


def triplet(rows, cols, values, shape) -> ca.DM:
    """A sparse DM from triplets, duplicates summed."""
    keys = np.asarray(cols, dtype=np.int64) * shape[0] + np.asarray(rows, dtype=np.int64)
    unique, inverse = np.unique(keys, return_inverse=True)
    summed = np.bincount(inverse, weights=values, minlength=len(unique))
    return ca.DM(_compressed(unique, shape), summed)


def _compressed(keys: np.ndarray, shape) -> ca.Sparsity:
    """The sparsity of the sorted, unique column-major keys (col * rows + row), built in
    compressed form (``Sparsity.triplet`` sorts again: 30% of the scatter's build)."""
    col = keys // shape[0]
    colind = np.concatenate([[0], np.cumsum(np.bincount(col, minlength=shape[1]))])
    return ca.Sparsity(shape[0], shape[1], colind.tolist(), (keys % shape[0]).tolist())


def nonzeros(expr: ca.MX) -> ca.MX:
    """The nonzeros of a sparse expression as a dense column (their storage order)."""
    return ca.sparsity_cast(expr, ca.Sparsity.dense(expr.nnz(), 1))


def _global_pattern(rows: np.ndarray, cols: np.ndarray, shape) -> tuple[ca.Sparsity, np.ndarray]:
    """A CasADi sparsity holding (rows, cols), and each pair's position in its nonzeros."""
    keys = cols.astype(np.int64) * shape[0] + rows
    unique, inverse = np.unique(keys, return_inverse=True)  # column-major = CasADi's order
    return _compressed(unique, shape), inverse


def _expand_rows(A: PolynomialRows, rows: np.ndarray):
    """For each requested row of A, its entries: (which request, column, entry index)."""
    lengths = A.indptr[rows + 1] - A.indptr[rows]
    request = np.repeat(np.arange(len(rows)), lengths)
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    entry = A.indptr[rows][request] + np.arange(len(request)) - offsets[request]
    return request, A.indices[entry], entry


@dataclass(frozen=True)
class Entries:
    """Entries of a sparse matrix, each one source value times a polynomial in T:
    ``M[rows[e], cols[e]] += sum_d T^d coefficients[d][e] * source[src[e]]`` (duplicates
    summed)."""

    rows: np.ndarray
    cols: np.ndarray
    src: np.ndarray
    coefficients: list[np.ndarray]  # one per power of T
    n_src: int

    @classmethod
    def of(cls, rows, cols, src, coefficients: list[np.ndarray], n_src: int) -> Entries:
        """Without the entries whose polynomial is zero."""
        keep = np.any([c != 0.0 for c in coefficients], axis=0)
        return cls(np.asarray(rows)[keep], np.asarray(cols)[keep], np.asarray(src)[keep],
                   [np.asarray(c, dtype=float)[keep] for c in coefficients], n_src)

    @classmethod
    def constant(cls, rows, cols, n_src: int | None = None, src=None) -> Entries:
        """Entries of coefficient 1 (source e for entry e unless ``src`` says)."""
        rows = np.asarray(rows, dtype=np.int64)
        src = np.arange(len(rows)) if src is None else np.asarray(src, dtype=np.int64)
        return cls(rows, np.asarray(cols, dtype=np.int64), src, [np.ones(len(rows))],
                   len(rows) if n_src is None else n_src)

    @classmethod
    def of_sparsity(cls, sp: ca.Sparsity, row_offset: int = 0, columns=None) -> Entries:
        """One entry per structural nonzero of ``sp`` (source = its nonzero index), rows
        shifted by ``row_offset``, columns renamed by ``columns`` (a selection)."""
        rows, cols = (np.array(v, dtype=np.int64) for v in sp.get_triplet())
        if columns is not None:
            cols = np.asarray(columns)[cols]
        return cls.constant(row_offset + rows, cols, sp.nnz())


class Assembly:
    """A sparse matrix summed from parts (``Entries`` over each part's source values) by one
    product with a constant matrix: ``nz(M) = S @ [v_1; T v_1; ...; v_2; ...]``, one block per
    part and power of T. One product instead of one per part and power and the sums of their
    patterns: Kinova's compiled Hessian call 14-17 -> 8.7-9.2 ms (its per-point map: 3.6 ms),
    its Jacobian 8-9 -> 5.1 ms; P1's callbacks 36 -> 23 ms per solve (IPOPT's statistics)."""

    def __init__(self, shape: tuple[int, int], parts: list[Entries]) -> None:
        rows, cols, src, coefficients, self.blocks = [], [], [], [], []
        offset = 0
        for index, part in enumerate(parts):
            r, c = part.rows, part.cols
            for degree, coefficient in enumerate(part.coefficients):
                used = coefficient != 0.0
                if not np.any(used):
                    continue
                rows.append(r[used])
                cols.append(c[used])
                src.append(offset + part.src[used])
                coefficients.append(coefficient[used])
                self.blocks.append((index, degree))
                offset += part.n_src
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        self.pattern, position = _global_pattern(rows, cols, shape)
        self.S = triplet(position, np.concatenate(src), np.concatenate(coefficients),
                         (self.pattern.nnz(), offset))

    def __call__(self, values: list[ca.MX], T) -> ca.MX:
        """The matrix for the parts' source values (in the parts' order) and duration T."""
        sources = [values[index] if degree == 0 else T**degree * values[index]
                   for index, degree in self.blocks]
        return ca.sparsity_cast(ca.mtimes(self.S, ca.vertcat(*sources)), self.pattern)


def jacobian_scatter(A: PolynomialRows, z_size: int, J_sp: ca.Sparsity,
                     row_offsets: np.ndarray, K: int) -> Entries:
    """Scatter of the per-point Jacobians J_j (pattern J_sp) into the rows J_j A_j of jac_g."""
    J_rows, J_cols = (np.array(v) for v in J_sp.get_triplet())
    nnz_pt = len(J_rows)
    point = np.repeat(np.arange(K), nnz_pt)
    local = np.tile(np.arange(nnz_pt), K)
    request, cols, entry = _expand_rows(A, point * z_size + J_cols[local])
    rows = row_offsets[point[request]] + J_rows[local[request]]
    src = point[request] * nnz_pt + local[request]
    coefficients = [d[entry] for d in A.data[:A.degree + 1]]
    return Entries.of(rows, cols, src, coefficients, nnz_pt * K)


def hessian_scatter(A: PolynomialRows, z_size: int, H_sp: ca.Sparsity, K: int) -> Entries:
    """Scatter of the per-point Hessians H_j (full pattern H_sp) into triu(sum A_j^T H_j A_j)."""
    H_rows, H_cols = (np.array(v) for v in H_sp.get_triplet())
    nnz_pt = len(H_rows)
    point = np.repeat(np.arange(K), nnz_pt)
    local = np.tile(np.arange(nnz_pt), K)
    r1, r2 = point * z_size + H_rows[local], point * z_size + H_cols[local]
    len1 = A.indptr[r1 + 1] - A.indptr[r1]
    len2 = A.indptr[r2 + 1] - A.indptr[r2]
    pairs = len1 * len2
    k = np.repeat(np.arange(len(r1)), pairs)
    t = np.arange(len(k)) - np.concatenate([[0], np.cumsum(pairs)[:-1]])[k]
    e1 = A.indptr[r1[k]] + t // len2[k]
    e2 = A.indptr[r2[k]] + t % len2[k]
    g1, g2 = A.indices[e1], A.indices[e2]
    upper = g1 <= g2
    src = (point[k] * nnz_pt + local[k])[upper]
    e1, e2 = e1[upper], e2[upper]
    a = [d[e1] for d in A.data[:A.degree + 1]]
    b = [d[e2] for d in A.data[:A.degree + 1]]
    products = [sum(a[i] * b[d - i] for i in range(max(0, d - A.degree), min(d, A.degree) + 1))
                for d in range(2 * A.degree + 1)]  # (sum_i T^i a_i)(sum_j T^j b_j)
    return Entries.of(g1[upper], g2[upper], src, products, nnz_pt * K)
