"""Exact propagation of the plant between breakpoints, and the ZOH matrices built from it.

``propagate`` computes ``e^{A tau} x + Gamma(tau) u`` (``Gamma(tau) = int_0^tau e^{A s} ds B``)
by a sub-stepped Taylor series of the augmented system ``[A B; 0 0]``, accurate to
rounding, with scaling and squaring for stiff plants; a first-order plant takes the
closed form (`propagate1`). The event steps chain it through the breakpoints of a
piecewise-constant input (`state_at`), and the discretisation uses the very same
propagator (`zoh_batch`, `zoh1_batch`), so the regular and the event path of the
simulator integrate the same dynamics.

Examples
--------
>>> import math
>>> import numpy as np
>>> from relaytune._engine.propagate import zoh1_batch
>>> phi, g1, g2 = np.empty(1), np.empty(1), np.empty(1)
>>> zoh1_batch(np.array([-0.5]), np.array([0.5]), np.array([0.1]), np.array([0.0]), phi, g1, g2)
>>> bool(phi[0] == math.exp(-0.05)), round(float(g2[0]), 12)   # Gamma = 1 - e^{-dt/T}
(True, 0.048770575499)
"""

from __future__ import annotations

import math

import numpy as np

from relaytune._engine.jit import entry, inner


@inner(_nrt=False)
def propagate1(a, b, x, u, tau):  # pragma: no cover - numba
    """``e^{a tau} x + b u (e^{a tau} - 1)/a``: the first-order closed form (`x` for ``tau <= 0``)."""
    if tau <= 0.0:
        return x
    at = a * tau
    if at != 0.0:
        return x * math.exp(at) + b * u * (math.expm1(at) / a)
    return x + b * u * tau


@inner(_nrt=False)
def work_rows(n):  # pragma: no cover - numba
    """Rows of the propagators' scratch for n states: three vectors, the stiff path's result,
    and four (n + 1) x (n + 1) matrices; it has ``n + 1`` columns."""
    return 4 + 4 * (n + 1)


@inner(_nrt=False)
def propagate(A, B, norm_a, x, u, tau, out, work):  # pragma: no cover - numba
    """``out = e^{A tau} x + Gamma(tau) u`` by sub-stepped Taylor series of [A B; 0 0].

    `work` is the scratch of `work_rows` rows and ``n + 1`` columns (no allocation in the
    event path). A first-order plant takes its closed form instead. `out` may be `x`.
    """
    n = x.shape[0]
    if tau <= 0.0:
        for i in range(n):
            out[i] = x[i]
        return
    if n == 1:
        out[0] = propagate1(A[0, 0], B[0], x[0], u, tau)
        return
    nsub = 1
    if norm_a * tau > 0.5:
        nsub = int(math.ceil(norm_a * tau / 0.5))
    if nsub > 32:
        # stiff (widely spread time constants): scaling and squaring of the augmented matrix
        # instead of nsub steps; a Taylor series of [A B; 0 0] tau / 2^s (norm <= 0.5) squared
        # s times costs O(n^3 log(nsub)) instead of O(n^2 nsub). Its matrices live in `work`
        # below the first four rows: nothing is allocated, so this compiles and runs without
        # numba's runtime whatever calls it first.
        N = n + 1
        sq = int(math.ceil(math.log2(nsub)))
        h = tau / 2.0**sq
        M = work[4:4 + N, :N]
        E = work[4 + N:4 + 2 * N, :N]
        term = work[4 + 2 * N:4 + 3 * N, :N]
        tmp = work[4 + 3 * N:4 + 4 * N, :N]
        for i in range(N):
            for l in range(N):
                M[i, l] = 0.0
                E[i, l] = 1.0 if i == l else 0.0
                term[i, l] = 1.0 if i == l else 0.0
        for i in range(n):
            for l in range(n):
                M[i, l] = A[i, l] * h
            M[i, n] = B[i] * h
        for j in range(1, 30):
            # term <- term M / j
            for i in range(N):
                for l in range(N):
                    acc = 0.0
                    for q in range(N):
                        acc += term[i, q] * M[q, l]
                    tmp[i, l] = acc / j
            big = 0.0
            for i in range(N):
                for l in range(N):
                    term[i, l] = tmp[i, l]
                    E[i, l] += tmp[i, l]
                    big = max(big, abs(tmp[i, l]))
            if big < 1e-18:
                break
        for _ in range(sq):
            for i in range(N):
                for l in range(N):
                    acc = 0.0
                    for q in range(N):
                        acc += E[i, q] * E[q, l]
                    tmp[i, l] = acc
            for i in range(N):
                for l in range(N):
                    E[i, l] = tmp[i, l]
        # `out` may be `x` (in-place propagation): the result goes through row 3 first
        for i in range(n):
            acc = E[i, n] * u
            for l in range(n):
                acc += E[i, l] * x[l]
            work[3, i] = acc
        for i in range(n):
            out[i] = work[3, i]
        return
    h = tau / nsub
    # rows of `work` indexed in place: a row view would cost two atomic refcount
    # operations per call, which dominated the event path
    for i in range(n):
        work[0, i] = x[i]
    for _ in range(nsub):
        # term_0 = z = [cur, u]; term_{j+1} = (A term_j + B u_j) h/(j+1) with u_j = u for j = 0, else 0
        acc_norm = 0.0
        for i in range(n):
            work[1, i] = work[0, i]
            out[i] = work[0, i]
            acc_norm += abs(work[0, i])
        first = True
        for j in range(40):
            tn = 0.0
            for i in range(n):
                s = 0.0
                for l in range(n):
                    s += A[i, l] * work[1, l]
                if first:
                    s += B[i] * u
                work[2, i] = s * h / (j + 1)
                tn += abs(work[2, i])
            first = False
            for i in range(n):
                work[1, i] = work[2, i]
                out[i] += work[2, i]
            scale = acc_norm + abs(u) * h
            if tn <= 1e-18 * (scale + 1e-300):
                break
        for i in range(n):
            work[0, i] = out[i]


@inner(_nrt=False)
def state_at(A, B, norm_a, x0, tau, fdt, g_before, g_after, level, ev_off, ev_d, n_ev, out, work):  # pragma: no cover
    """State at ``t_k + tau`` from ``x0`` at ``t_k``: chain the piecewise-constant input.

    Input on the step: grid value ``g_before`` until ``fdt`` then ``g_after``, plus the
    running event ``level``, plus the step's events (offsets ``ev_off`` sorted, jumps ``ev_d``).
    """
    n = x0.shape[0]
    # propagate `out` in place piece by piece (a row view of `work` as the running
    # state would cost two atomic refcount operations per call)
    for i in range(n):
        out[i] = x0[i]
    t0 = 0.0
    lev = level
    e = 0
    grid_switched = fdt <= 0.0
    while t0 < tau:
        # next breakpoint
        nb = tau
        if not grid_switched and fdt < nb:
            nb = fdt
        if e < n_ev and ev_off[e] < nb:
            nb = ev_off[e]
        u = (g_after if grid_switched else g_before) + lev
        if nb > t0:
            propagate(A, B, norm_a, out, u, nb - t0, out, work)
        t0 = nb
        if not grid_switched and fdt <= t0:
            grid_switched = True
        while e < n_ev and ev_off[e] <= t0:
            lev += ev_d[e]
            e += 1
        if t0 >= tau:
            break


@inner(_nrt=False)
def state_at1(a, b, x0, tau, fdt, g_before, g_after, level, ev_off, ev_d, n_ev):  # pragma: no cover
    """`state_at` of a first-order plant (``A = [[a]]``, ``B = [b]``), same operations.

    The event path of a scalar plant calls this in its root finding; the array
    version costs two atomic reference-count updates per array argument per call,
    which made each relay switch cost microseconds.
    """
    cur = x0
    t0 = 0.0
    lev = level
    e = 0
    grid_switched = fdt <= 0.0
    while t0 < tau:
        nb = tau
        if not grid_switched and fdt < nb:
            nb = fdt
        if e < n_ev and ev_off[e] < nb:
            nb = ev_off[e]
        u = (g_after if grid_switched else g_before) + lev
        if nb > t0:
            cur = propagate1(a, b, cur, u, nb - t0)
        t0 = nb
        if not grid_switched and fdt <= t0:
            grid_switched = True
        while e < n_ev and ev_off[e] <= t0:
            lev += ev_d[e]
            e += 1
        if t0 >= tau:
            break
    return cur


@inner()
def input_at(tau, fdt, g_before, g_after, level, ev_off, ev_d, n_ev):  # pragma: no cover
    """Plant input just before ``t_k + tau`` (for the feed-through term)."""
    u = g_before if (fdt > 0.0 and tau <= fdt) else g_after
    u += level
    for e in range(n_ev):
        if ev_off[e] < tau:
            u += ev_d[e]
    return u


@inner()
def zoh_matrices(A, B, norm_a, dt, f, Phi, G1, G2):  # pragma: no cover - numba
    """Exact ZOH matrices with the fractional dead-time split (see plants._discretize).

    ``Phi = e^{A dt}``; with ``f > 0`` ``G2 = Gamma((1-f) dt)`` and
    ``G1 = e^{A (1-f) dt} Gamma(f dt)``, else ``G1 = 0`` and ``G2 = Gamma(dt)``. They are
    computed with the same propagator as the event steps, so the regular and the
    event path of the simulator integrate the same dynamics.
    """
    n = A.shape[0]
    work = np.empty((work_rows(n), n + 1))
    e = np.zeros(n)
    col = np.zeros(n)
    zero = np.zeros(n)
    for j in range(n):
        e[:] = 0.0
        e[j] = 1.0
        propagate(A, B, norm_a, e, 0.0, dt, col, work)
        for i in range(n):
            Phi[i, j] = col[i]
    if f == 0.0:
        G1[:] = 0.0
        propagate(A, B, norm_a, zero, 1.0, dt, G2, work)
    else:
        propagate(A, B, norm_a, zero, 1.0, (1.0 - f) * dt, G2, work)
        propagate(A, B, norm_a, zero, 1.0, f * dt, col, work)
        propagate(A, B, norm_a, col, 0.0, (1.0 - f) * dt, G1, work)


@entry(nogil=True)
def zoh_batch(A, B, norm_a, dt, f, Phi, G1, G2):  # pragma: no cover - numba
    """`zoh_matrices` over a stack of plants (leading axis)."""
    for j in range(A.shape[0]):
        zoh_matrices(A[j], B[j], norm_a[j], dt[j], f[j], Phi[j], G1[j], G2[j])


@inner(_nrt=False)
def lower_triangular(Phi):  # pragma: no cover - numba
    """Whether `Phi` is lower triangular.

    Cascades (the reference circuit, lag chains) give a lower-triangular `Phi`; the
    regular steps then skip its exact zeros, which halves the work and changes no sum.
    """
    n = Phi.shape[0]
    for i in range(n):
        for l in range(i + 1, n):
            if Phi[i, l] != 0.0:
                return False
    return True


@entry(_nrt=False, nogil=True)
def zoh1_batch(a, b, dt, f, Phi, G1, G2):  # pragma: no cover - numba
    """`zoh_batch` of first-order plants (``A = [[a]]``, ``B = [b]``; 1-d arrays), the same
    operations as `zoh_matrices` on them, without compiling the matrix propagators."""
    for j in range(a.shape[0]):
        Phi[j] = propagate1(a[j], b[j], 1.0, 0.0, dt[j])
        if f[j] == 0.0:
            G1[j] = 0.0
            G2[j] = propagate1(a[j], b[j], 0.0, 1.0, dt[j])
        else:
            G2[j] = propagate1(a[j], b[j], 0.0, 1.0, (1.0 - f[j]) * dt[j])
            col = propagate1(a[j], b[j], 0.0, 1.0, f[j] * dt[j])
            G1[j] = propagate1(a[j], b[j], col, 0.0, (1.0 - f[j]) * dt[j])
