"""The compiled kernel of the assembly task's paired games (numba; its compiled code is cached on
disk beside this file, so a process loads it instead of compiling). Imported only by
:func:`hrcopt.tasks.assembly.simulation.progressive_games` when it plays many games: loading
numba costs a few tenths of a second, which one configuration's games do not repay."""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["progressive_kernel", "progressive_summary"]


@numba.njit(cache=True, nogil=True)
def progressive_kernel(u, i1, i3, th, tr, r_g_a, r_g_b):  # pragma: no cover - compiled
    """Play both games of every pair from one uniform per (game, slot).

    A slot is the run b^k x (k b's, then x = g or w): P(k, x) = I3^k (I1 or I2). With
    v = 1 - u in (0, 1], k = floor(log v / log I3) (v in (I3^(k+1), I3^k]) and, within that
    interval, the position (v - I3^(k+1)) / (I3^k - I3^(k+1)) is uniform and independent of k:
    x = g when it is <= I1 / (I1 + I2). For k = 0 this is plain inversion of (I3 | I1 | I2).
    ``r_g_*``: the robot's answer to g (0 = g, 1 = w) of the policy (a) and the baseline (b);
    w is answered by g and b by c. Returns per-game times of (a), of (b), and (a)'s N_he/N_ha.
    """
    games, width = u.shape
    time_a = np.empty(games)
    time_b = np.empty(games)
    ratio_a = np.empty(games)
    p = 1.0 - i3
    log_i3 = np.log(i3) if i3 > 0.0 else -np.inf
    q_g = i1 / p
    by_log = i3 > 0.6  # E[b's per slot] = I3 / (1 - I3) > 1.5: invert by log
    t_b = th[2] + tr[2]  # a human b answered by c
    t_w = th[1] + tr[0]  # a human w answered by g
    g_a = th[0] + tr[r_g_a]  # a human g answered by the policy (not the last cube)
    g_b = th[0] + tr[r_g_b]
    step_a = 2 if r_g_a == 0 else 1  # cubes placed by g answered by g, or by w
    step_b = 2 if r_g_b == 0 else 1
    same = r_g_a == r_g_b  # the same policy plays the same stream: one game, twice
    # Below, each slot's time and cubes are chosen, not branched on (the choice depends on a
    # random draw, a branch would be mispredicted half the time): the same sums, in the same
    # order, as the plain if/else.
    for i in range(games):
        placed_a = 0
        placed_b = width if same else 0
        ta = 0.0
        tb = 0.0
        errors = 0
        actions = 0
        for j in range(width):
            if placed_a >= width and placed_b >= width:
                break
            v = 1.0 - u[i, j]
            if v > i3:
                nb = 0
                good = v - i3 <= i1
            else:
                if by_log:
                    nb = int(np.floor(np.log(v) / log_i3))
                    hi = np.exp(nb * log_i3)
                    if v > hi:  # rounding at an interval's edge
                        nb -= 1
                        hi = np.exp(nb * log_i3)
                    lo = hi * i3
                    if v <= lo:
                        nb += 1
                        hi, lo = lo, lo * i3
                else:  # few b's expected: walk down the intervals
                    nb = 1
                    hi = i3
                    lo = i3 * i3
                    while v <= lo:
                        nb += 1
                        hi = lo
                        lo = lo * i3
                good = (v - lo) <= q_g * (hi - lo)
            if placed_a < width:
                if nb:
                    ta += nb * t_b
                errors += nb
                actions += nb + 1
                last = placed_a + 1 >= width  # a g now places the last cube: no robot action
                ta += (th[0] if last else g_a) if good else t_w
                placed_a += (1 if last else step_a) if good else 1
            if placed_b < width:
                if nb:
                    tb += nb * t_b
                last = placed_b + 1 >= width
                tb += (th[0] if last else g_b) if good else t_w
                placed_b += (1 if last else step_b) if good else 1
        time_a[i] = ta
        time_b[i] = ta if same else tb
        ratio_a[i] = errors / actions
    return time_a, time_b, ratio_a


@numba.njit(cache=True, nogil=True)
def _moments(x):  # pragma: no cover - compiled
    """(mean, population std, min, max) of x by sequential sums (two passes): the numpy path
    (:func:`hrcopt.tasks.assembly.simulation.progressive_summary`) sums in the same order,
    so both give the same numbers to the last bit."""
    n = x.size
    total = 0.0
    low = x[0]
    high = x[0]
    for k in range(n):
        total += x[k]
        low = min(low, x[k])
        high = max(high, x[k])
    mean = total / n
    squares = 0.0
    for k in range(n):
        d = x[k] - mean
        squares += d * d
    return mean, np.sqrt(squares / n), low, high


@numba.njit(cache=True, nogil=True)
def progressive_summary(u, i1, i3, th, tr, r_g_a, r_g_b):  # pragma: no cover - compiled
    """:func:`progressive_kernel`'s games reduced where they are played, without the GIL:
    (mean, std, min, max) of (a)'s times, the same of (b)'s, and the mean of (a)'s N_he/N_ha."""
    time_a, time_b, ratio_a = progressive_kernel(u, i1, i3, th, tr, r_g_a, r_g_b)
    first = _moments(time_a)
    second = first if r_g_a == r_g_b else _moments(time_b)  # the same policy: the same games
    return first, second, _moments(ratio_a)[0]
