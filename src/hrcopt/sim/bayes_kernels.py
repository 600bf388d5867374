"""The compiled loops of the Bayes-adaptive robot (:mod:`hrcopt.sim.bayes_adaptive`): the
layers' backward induction, a fixed plan's values against many humans and their expectation
over a quadrature rule. Plain Python here, compiled by :func:`hrcopt.compiled.bind` at the end:
ahead of time when the package was installed (a run then does not import numba), else by numba
just in time. A module of their own, so that an edit of the robot's Python keeps them compiled."""

from __future__ import annotations

import numpy as np

from hrcopt.compiled import bind

__all__ = ["PLAN_BLOCK", "backward_layers", "expected_plan_values", "plan_values"]


def backward_layers(frontier, sizes, offset, vectors, up, kind, children, slot_action, delta, next_state, root, row, cost,  # noqa: ANN001, ANN202
              alpha, theta, urn, slots, choose, done, allowed, tie, stop):
    """The layers' backward induction (see :meth:`BayesAdaptiveRobot._run`): nodes are
    numbered parents first, so one pass in decreasing order values every iteration tree, for
    the M frontiers or humans at once (innermost). The human's probabilities at a turn are
    restricted to its legal actions and renormalised (the urn's: the Dirichlet's aggregation, see
    :meth:`BayesAdaptiveRobot._restrictions`). With ``choose`` the robot's slot is the best of
    column 0, whose iterations cost ``tie`` more (the tie-break), and the other columns follow it;
    otherwise only the nodes the given slots reach are valued. A decision node's values are its
    chosen child's row (``src``), not a copy; against known humans each chance node's legal
    mass is summed once (``Z``: it is the same at every count vector); two layers' buffers
    alternate. Returns the values of the first task state at every count vector of layer
    ``stop``: [V_stop, M]."""
    H = sizes.size - 1
    S = root.size
    M = frontier.shape[2]
    K = alpha.size
    n_nodes = kind.size
    width = children.shape[1]
    nxt = np.empty((S, sizes[H], M))  # layer N + 1's values, then (swapped) layer N's: every entry read is written first
    nxt[:] = frontier
    cur = np.empty((S, sizes[H], M))
    X = np.empty((n_nodes, M))
    src = np.arange(n_nodes)  # the row of X holding a node's values: a decision node's is its chosen child's
    p = np.empty((K, M))  # the human's probabilities, actions first: contiguous over the M columns
    for a in range(K):
        for m in range(M):
            p[a, m] = theta[m, a]
    z = np.empty(M)
    Z = np.zeros((n_nodes, M))  # without the urn: each chance node's legal mass, the same at every count vector
    if not urn:
        for n in range(n_nodes):
            if kind[n] == 0:
                for j in range(width):
                    a = slot_action[n, j]
                    if children[n, j] >= 0 and a >= 0:
                        for m in range(M):
                            Z[n, m] += p[a, m] if p[a, m] > 0.0 else 0.0
    need = np.ones(n_nodes, dtype=np.bool_)  # the nodes whose values are read: with the slots given, those the slots reach
    A = alpha.sum()
    for N in range(H - 1, stop - 1, -1):
        V = sizes[N]
        base = offset[N]
        for v in range(V):
            if urn:
                for a in range(K):
                    q = (alpha[a] + vectors[base + v, a]) / (A + N)
                    for m in range(M):
                        p[a, m] = q
            if not choose:
                need[:] = False
                for s in range(S):
                    need[root[s]] = True
                for n in range(n_nodes):
                    if need[n] and kind[n] == 0:
                        for j in range(width):
                            if children[n, j] >= 0 and slot_action[n, j] >= 0:
                                need[children[n, j]] = True
                    elif need[n] and kind[n] != 2:
                        need[children[n, slots[row[n], base + v]]] = True
            for n in range(n_nodes - 1, -1, -1):
                if not need[n]:
                    continue
                k = kind[n]
                if k == 2:
                    nx = next_state[n]
                    here = cost[n]
                    if nx == done:
                        for m in range(M):
                            X[n, m] = here
                        if choose:
                            X[n, 0] = here + tie
                    else:
                        u = up[delta[n], base + v]
                        for m in range(M):
                            X[n, m] = here + nxt[nx, u, m]
                        if choose:
                            X[n, 0] = (here + tie) + nxt[nx, u, 0]
                elif k == 0:
                    for m in range(M):
                        X[n, m] = 0.0
                    if urn:
                        for m in range(M):
                            z[m] = 0.0
                    for j in range(width):
                        c = children[n, j]
                        a = slot_action[n, j]
                        if c >= 0 and a >= 0:
                            c = src[c]
                            if urn:
                                for m in range(M):
                                    q = p[a, m]
                                    X[n, m] += q * X[c, m] if q > 0.0 else 0.0
                                    z[m] += q if q > 0.0 else 0.0
                            else:
                                for m in range(M):
                                    q = p[a, m]
                                    X[n, m] += q * X[c, m] if q > 0.0 else 0.0
                    if urn:
                        for m in range(M):
                            X[n, m] = X[n, m] / z[m] if z[m] > 0.0 else np.inf
                    else:
                        for m in range(M):
                            X[n, m] = X[n, m] / Z[n, m] if Z[n, m] > 0.0 else np.inf
                else:
                    r = row[n]
                    if choose:
                        best = np.inf
                        arg = 0
                        for j in range(width):
                            c = children[n, j]
                            if c >= 0 and allowed[n, j] and X[src[c], 0] < best:
                                best = X[src[c], 0]
                                arg = j
                        slots[r, base + v] = arg
                        src[n] = src[children[n, arg]]
                    else:
                        src[n] = src[children[n, slots[r, base + v]]]
            for s in range(S):
                c = src[root[s]]
                for m in range(M):
                    cur[s, v, m] = X[c, m]
        nxt, cur = cur, nxt
    return nxt[0, :sizes[stop]].copy()


#: humans per block of :func:`plan_values` and :func:`expected_plan_values`: innermost in the
#: loops of :func:`_block_values` (SIMD over the humans)
PLAN_BLOCK = 256


def _block_values(P, C, P0, C0, mask, th, n, V, singular):  # noqa: ANN001, ANN202
    """The values V [S, :n] of a fixed plan against the first n humans of ``th`` [K, W] (theta
    transposed: the humans innermost, so every loop runs over them) and which of them are
    ``singular`` [:n] (see :func:`plan_values`). Every human's arithmetic is its own, in the same
    order whatever the others (``error_model="numpy"``: the divisions a zero could reach are
    guarded or, for a singular system, discarded)."""
    K = th.shape[0]
    S = C.shape[1]
    W = th.shape[1]
    A = np.empty((S, S, W))
    b = np.empty((S, W))
    z = np.empty(W)
    x = np.empty(W)
    f = np.empty(W)
    big = np.empty(W)
    piv = np.empty(W, dtype=np.int64)
    for s in range(S):
        for i in range(n):
            z[i] = 0.0
        for a in range(K):
            if mask[s, a]:
                for i in range(n):
                    z[i] += th[a, i]
        for i in range(n):
            x[i] = 0.0
        for a in range(K):
            c = C[a, s]
            for i in range(n):
                x[i] += th[a, i] * c
        c0 = C0[s]
        for i in range(n):
            b[s, i] = (x[i] / z[i] if z[i] > 0.0 else 0.0) + c0
        for t in range(S):
            for i in range(n):
                x[i] = 0.0
            for a in range(K):
                q = P[a, s, t]
                for i in range(n):
                    x[i] += th[a, i] * q
            eye = 1.0 if s == t else 0.0
            q0 = P0[s, t]
            for i in range(n):
                A[s, t, i] = eye - ((x[i] / z[i] if z[i] > 0.0 else 0.0) + q0)
    for i in range(n):
        singular[i] = False
    for col in range(S):
        for i in range(n):
            piv[i] = col
            big[i] = abs(A[col, col, i])
        for r in range(col + 1, S):
            for i in range(n):
                if abs(A[r, col, i]) > big[i]:
                    big[i] = abs(A[r, col, i])
                    piv[i] = r
        for i in range(n):
            if big[i] <= 1e-300:
                singular[i] = True
            r = piv[i]
            if r != col:
                for t in range(S):
                    A[col, t, i], A[r, t, i] = A[r, t, i], A[col, t, i]
                b[col, i], b[r, i] = b[r, i], b[col, i]
        for r in range(col + 1, S):
            for i in range(n):
                f[i] = A[r, col, i] / A[col, col, i]
            for t in range(col, S):
                for i in range(n):
                    A[r, t, i] = A[r, t, i] - f[i] * A[col, t, i] if f[i] != 0.0 else A[r, t, i]
            for i in range(n):
                b[r, i] = b[r, i] - f[i] * b[col, i] if f[i] != 0.0 else b[r, i]
    for s in range(S - 1, -1, -1):
        for i in range(n):
            x[i] = b[s, i]
        for t in range(s + 1, S):
            for i in range(n):
                x[i] -= A[s, t, i] * V[t, i]
        for i in range(n):
            V[s, i] = x[i] / A[s, s, i]


def plan_values(P, C, P0, C0, mask, theta):  # noqa: ANN001, ANN202
    """V [M, S] of a fixed plan against humans ``theta`` [M, K] (see
    :meth:`BayesAdaptiveRobot._plan_values`): per human the transitions T[s, s'] = sum_a
    theta_a P[a, s, s'] / theta_R(s) + P0[s, s'] (R(s) the legal actions at s: theta restricted
    and renormalised) and costs likewise, then (I - T) V = c by Gaussian elimination with
    partial pivoting; a singular system (a plan that never completes the task) gives inf. The
    humans go by blocks of ``PLAN_BLOCK`` (:func:`_block_values`): a human's values do not
    depend on the others."""
    M, K = theta.shape
    S = C.shape[1]
    out = np.empty((M, S))
    W = max(1, min(M, PLAN_BLOCK))
    th = np.empty((K, W))
    V = np.empty((S, W))
    singular = np.empty(W, dtype=np.bool_)
    for start in range(0, M, W):
        n = min(W, M - start)
        for a in range(K):
            for i in range(n):
                th[a, i] = theta[start + i, a]
        _block_values(P, C, P0, C0, mask, th, n, V, singular)
        for i in range(n):
            for s in range(S):
                out[start + i, s] = np.inf if singular[i] else V[s, i]
    return out


def expected_plan_values(P, C, P0, C0, mask, xs, ws):  # noqa: ANN001, ANN202
    """E[V^plan_theta] [m, S] over each row's product rule (see
    :meth:`BayesAdaptiveRobot._expected_plan_values`): the stick-breaking coordinates' nodes
    ``xs`` and weights ``ws`` [m, K - 1, nodes] (:func:`~hrcopt.sim.bayes_adaptive.stick_rules`)
    give the points theta_k = x_k prod_{j<k} (1 - x_j) (the last the rest) with weights prod_k w_k,
    the grid's last coordinate varying fastest (:func:`~hrcopt.sim.bayes_adaptive.dirichlet_quadrature`'s
    order), valued by blocks (:func:`_block_values`) and summed in that order; no point is
    stored. Also returns whether every point's values are finite (a plan that completes the
    task against every human of the rule)."""
    m, D, nodes = xs.shape
    K = D + 1
    S = C.shape[1]
    Q = nodes ** D
    W = max(1, min(Q, PLAN_BLOCK))
    out = np.zeros((m, S))
    th = np.empty((K, W))
    wt = np.empty(W)
    index = np.empty(D, dtype=np.int64)
    V = np.empty((S, W))
    singular = np.empty(W, dtype=np.bool_)
    finite = True
    for row in range(m):
        for start in range(0, Q, W):
            n = min(W, Q - start)
            for i in range(n):
                rest = start + i
                for k in range(D - 1, -1, -1):  # the point's node per coordinate, the last fastest
                    index[k] = rest % nodes
                    rest //= nodes
                left = 1.0
                w = 1.0
                for k in range(D):
                    xk = xs[row, k, index[k]]
                    th[k, i] = left * xk
                    left = left * (1.0 - xk)
                    w = w * ws[row, k, index[k]]
                th[D, i] = left
                wt[i] = w
            _block_values(P, C, P0, C0, mask, th, n, V, singular)
            for i in range(n):
                for s in range(S):
                    v = np.inf if singular[i] else V[s, i]
                    finite = finite and np.isfinite(v)
                    out[row, s] += wt[i] * v
    return out, finite


#: the loops this module offers, with the types the robot calls them with (C-contiguous arrays)
EXPORTS = {
    "backward_layers": "f8[:, ::1](f8[:, :, ::1], i8[::1], i8[::1], f8[:, ::1], i8[:, ::1], i8[::1], i8[:, ::1], i8[:, ::1], "
                       "i8[::1], i8[::1], i8[::1], i8[::1], f8[::1], f8[::1], f8[:, ::1], b1, i8[:, ::1], b1, i8, "
                       "b1[:, ::1], f8, i8)",
    "plan_values": "f8[:, ::1](f8[:, :, ::1], f8[:, ::1], f8[:, ::1], f8[::1], b1[:, ::1], f8[:, ::1])",
    "expected_plan_values": "Tuple((f8[:, ::1], b1))(f8[:, :, ::1], f8[:, ::1], f8[:, ::1], f8[::1], b1[:, ::1], "
                            "f8[:, :, ::1], f8[:, :, ::1])",
}
#: the loop they call, and its numba options
HELPERS = {"_block_values": {"error_model": "numpy"}}
bind(globals(), EXPORTS, HELPERS)
