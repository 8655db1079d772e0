"""A small dense linear solve on plain floats, for the few-unknown Newton systems of the
contact solves (n <= ~8: faster than a LAPACK call through numpy at this size)."""
from __future__ import annotations


def solve_small(J: list[list[float]], R: list[float]) -> list[float]:
    """x with J x = R by Gaussian elimination with scaled partial pivoting (J regular; J and R
    are not changed).  The pivot is the entry largest relative to its row's largest entry, so
    rows of very different scales (a permanent wheel's row in m/N next to a linear wheel's in
    N/N) cannot pick a tiny coupling term as pivot; the arithmetic is plain elimination."""
    n = len(R)
    A = [row[:] + [R[i]] for i, row in enumerate(J)]
    scale = {id(row): max(map(abs, row[:n])) or 1.0 for row in A}  # rows move: keyed by identity
    for k in range(n):
        p = max(range(k, n), key=lambda i: abs(A[i][k]) / scale[id(A[i])])
        A[k], A[p] = A[p], A[k]
        pivot = A[k][k]
        for i in range(k + 1, n):
            f = A[i][k] / pivot
            if f != 0.0:
                Ai, Ak = A[i], A[k]
                for j in range(k, n + 1):
                    Ai[j] -= f * Ak[j]
    x = [0.0] * n
    for k in range(n - 1, -1, -1):
        Ak = A[k]
        x[k] = (Ak[n] - sum(Ak[j] * x[j] for j in range(k + 1, n))) / Ak[k]
    return x
