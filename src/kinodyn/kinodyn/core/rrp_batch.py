# SPDX-License-Identifier: Apache-2.0
"""
Planar RRP arm: the inverse kinematics of many poses at once, vectorised, and of paths.

Every per-pose answer equals what :func:`kinodyn.core.rrp.solve_ik` answers for that pose with the
same seed (statuses and counts identical, values to 1e-9), with the same limit and tie rules;
``docs/robots.md``, section 1, has the derivation. ``follow_path`` seeds each pose by the first
solution of the last earlier pose that has one. Units and frames as in :mod:`kinodyn.core.rrp`.

Examples
--------
>>> import numpy as np
>>> from kinodyn.core.rrp import RRPArm
>>> batch = solve_ik_batch(RRPArm(a1=1.0), np.array([1.1, 0.0]), np.array([0.6, 3.0]),
...                        np.array([0.0, 0.0]))
>>> [int(s) for s in batch.status], [int(c) for c in batch.count]
([0, 1], [2, 0])

"""
import math
from typing import Iterator, NamedTuple, Optional, Tuple

from kinodyn.core.rrp import (HALF_PI, IKStatus, MOST_NEGATIVE, PI, PI_SQUARED, RRPArm, solve_ik,
                              TWO_PI)
import numpy as np


class IKBatch(NamedTuple):
    """
    Answer of :func:`solve_ik_batch` for N poses.

    status: (N,) uint8 IKStatus values. count: (N,) number of valid branches (0, 1 or 2).
    solutions: (N, 2, 3) [theta1 rad, theta2 rad, d3 m], valid branches first in the order
        solve_ik gives them, NaN where there is none (a view of a (2, 3, N) array when
        solve_ik_batch allocated it: each joint of each slot is contiguous in memory).
    discriminant: (N,) Delta [m^2]. singular: (N,) bool.
    """

    status: np.ndarray
    count: np.ndarray
    solutions: np.ndarray
    discriminant: np.ndarray
    singular: np.ndarray


_CHUNK = 16384   # poses per pass: the temporaries stay in cache instead of streaming through RAM
# follow_path: vectorised passes over the poses not yet settled before the rest is solved one
# pose after the other (see _solve_path).
_PATH_PASSES = 4


def solve_ik_batch(arm: RRPArm, px, py, phi, out: Optional[IKBatch] = None, seed=None,
                   follow_path: bool = False) -> IKBatch:
    """
    Vectorised :func:`solve_ik` over arrays of N poses (same semantics, no messages).

    px, py [m], phi [rad]: N values each. ``seed``: None, one seed (s1 [rad], s2 [rad],
    s3 [m]) for every pose, or an (N, 3) array of one seed per pose; as solve_ik's ``seed``.
    ``follow_path``: pose i is seeded by the first solution of the last earlier pose that has
    one; the poses before any solution by ``seed`` (None or one seed).
    ``out``: an IKBatch of arrays for N poses to write into (as returned by an earlier call),
    so that a control loop does not allocate every cycle.
    Raises ValueError for a seed that is not finite or not of one of these shapes.

    Examples
    --------
    >>> batch = solve_ik_batch(RRPArm(a1=1.0), [1.1, 1.1], [0.6, 0.6], [0.0, 0.0],
    ...                        seed=[(0.0, 0.0, 0.0), (2.5, -0.9, 1.9)])
    >>> batch.count.tolist(), batch.solutions[:, 0, 2].round(3).tolist()
    ([2, 2], [0.3, 1.9])

    """
    px, py, phi = (np.asarray(v, dtype=float).reshape(-1) for v in (px, py, phi))
    n = px.size
    if not px.size == py.size == phi.size:
        raise ValueError(f'px, py and phi must have one value per pose, got {px.size}, '
                         f'{py.size} and {phi.size}')
    targets = _seed_rows(seed, n, one_only=follow_path)
    if out is None:
        # solutions is (N, 2, 3) but laid out as (2, 3, N): each joint of each slot is one
        # contiguous row, which the computation writes at full speed.
        out = IKBatch(np.empty(n, np.uint8), np.empty(n, np.intp),
                      np.empty((2, 3, n)).transpose(2, 0, 1), np.empty(n), np.empty(n, bool))
    elif out.status.shape != (n,):
        raise ValueError(f'out holds {out.status.shape[0]} poses, not {n}')
    # NaN, inf and 0/0 are expected in the temporaries (unreachable poses, invalid input) and
    # are all accounted for in the answer.
    with np.errstate(invalid='ignore', over='ignore', divide='ignore'):
        if follow_path:
            _solve_path(arm, px, py, phi, out, None if targets is None else targets[:, 0])
        else:
            for start in range(0, n, _CHUNK):
                chunk = slice(start, start + _CHUNK)
                _solve_chunk(arm, px[chunk], py[chunk], phi[chunk], out, chunk,
                             None if targets is None else (targets[:, chunk], None))
    return out


def iter_solve_ik_batch(arm: RRPArm, px, py, phi, seed=None, follow_path: bool = False,
                        chunk: int = 65536) -> Iterator[Tuple[int, IKBatch]]:
    """
    Yield (index of the first pose, IKBatch) for consecutive chunks of ``chunk`` poses.

    The answers of :func:`solve_ik_batch` (same arguments), a chunk at a time, so that a caller
    can do other work in between (the node serves its other services). With ``follow_path``
    each chunk is seeded by the first solution of the last solved pose before it (or by
    ``seed``), so the chunks answer as one call does.
    """
    px, py, phi = (np.asarray(v, dtype=float).reshape(-1) for v in (px, py, phi))
    targets = _seed_rows(seed, px.size, one_only=follow_path)     # validated before any work
    carried = None if targets is None or px.size == 0 else targets[:, 0]
    for start in range(0, px.size, chunk):
        part = slice(start, start + chunk)
        if follow_path or targets is None:
            part_seed = carried
        else:
            part_seed = targets[:, part].T
        answer = solve_ik_batch(arm, px[part], py[part], phi[part], seed=part_seed,
                                follow_path=follow_path)
        if follow_path:
            solved = np.flatnonzero(answer.count)
            if solved.size:
                carried = answer.solutions[solved[-1], 0].copy()
        yield start, answer


def _seed_rows(seed, n: int, one_only: bool = False) -> Optional[np.ndarray]:
    """Return ``seed`` as a (3, n) array of per-pose seeds (None for None); ValueError if bad."""
    if seed is None:
        return None
    seed = np.asarray(seed, dtype=float)
    if seed.shape == (3,):
        rows = np.broadcast_to(seed[:, np.newaxis], (3, n))
    elif seed.shape == (n, 3) and not one_only:
        rows = seed.T
    else:
        wanted = 'one seed of 3 joint values' + ('' if one_only else f' or one per pose ({n}, 3)')
        raise ValueError(f'seed must be {wanted}, got an array of shape {seed.shape}')
    if not np.isfinite(seed).all():
        raise ValueError('seed must be finite joint values')
    return rows


def _solve_path(arm: RRPArm, px, py, phi, out: IKBatch, seed) -> None:
    """
    solve_ik_batch with follow_path: each pose seeded by the last earlier pose's first solution.

    The seeds depend on the answers. First a guess (:func:`_guess_path_seeds`); then passes:
    each solves every pose not yet settled with the seeds the previous answers imply. Pose 0's
    seed is ``seed`` in every pass, so after each pass the poses up to the first one whose
    implied seed changed are final (each was solved with the seed its final predecessor
    implies), and so is that pose's new seed: a pass settles at least one more pose, and a
    right guess settles all of them in one. After _PATH_PASSES passes the rest is solved one
    pose after the other with :func:`solve_ik`.
    """
    n = px.size
    targets, seeded = _guess_path_seeds(arm, px, py, phi, out, seed)
    settled = 0
    for _ in range(_PATH_PASSES):
        for start in range(settled, n, _CHUNK):
            chunk = slice(start, min(start + _CHUNK, n))
            _solve_chunk(arm, px[chunk], py[chunk], phi[chunk], out, chunk,
                         (targets[:, chunk], seeded[chunk]))
        implied, implied_seeded = _path_seeds(out, seed)
        changed = np.flatnonzero((implied_seeded != seeded) | (implied != targets).any(axis=0))
        if changed.size == 0:
            return
        settled = int(changed[0])
        targets, seeded = implied, implied_seeded
    current = tuple(targets[:, settled].tolist()) if seeded[settled] else None
    for i in range(settled, n):
        result = solve_ik(arm, float(px[i]), float(py[i]), float(phi[i]), seed=current)
        out.status[i] = result.status
        out.count[i] = len(result.solutions)
        out.solutions[i] = np.nan
        for slot, branch in enumerate(result.solutions):
            out.solutions[i, slot] = branch
        out.discriminant[i] = result.discriminant
        out.singular[i] = result.singular
        if result.solutions:
            current = result.solutions[0]


def _guess_path_seeds(arm: RRPArm, px, py, phi, out: IKBatch, seed):
    """
    Return a guess of the follow_path seeds (targets (3, N), seeded (N,)), as _path_seeds does.

    Every pose is solved with ``seed`` (or none). Where an angle has a single equivalent
    within its limits, the branches' values do not depend on the seed, only which one comes
    first: a map of the previous solved pose's first branch (slot 0 or 1 here) to this one's.
    Those maps are composed along the solved poses by a prefix scan (doubling: log2 N
    vectorised steps). The guess is exact unless an angle has two equivalents (limits wider
    than 2 pi, or an angle at +-pi), or a distance is a tie; the passes of _solve_path
    correct it.
    """
    n = px.size
    rows = None if seed is None else np.broadcast_to(seed[:, np.newaxis], (3, n))
    for start in range(0, n, _CHUNK):
        chunk = slice(start, start + _CHUNK)
        _solve_chunk(arm, px[chunk], py[chunk], phi[chunk], out, chunk,
                     None if rows is None else (rows[:, chunk], None))
    solved = np.flatnonzero(out.count > 0)
    branches = out.solutions[solved]                    # (M, 2, 3), slot 0 first
    one = out.count[solved] == 1
    branches[one, 1] = branches[one, 0]
    # step[m, x]: the slot that pose m reports first when seeded by slot x of pose m - 1
    step = np.zeros((solved.size, 2), np.intp)
    if solved.size > 1:
        for x in (0, 1):
            previous = branches[:-1, x]
            distance = [np.abs(branches[1:, y] - previous).sum(axis=1) for y in (0, 1)]
            step[1:, x] = distance[1] < distance[0]
    # prefix composition: after the loop, composed[m, x] = step[m](step[m-1](...step[0](x)))
    # (the first solved pose is seeded by ``seed`` or by nothing: step[0] = 0 either way)
    composed = step
    shift = 1
    while shift < solved.size:
        earlier = composed[:-shift]
        later = composed[shift:]
        composed = np.concatenate([composed[:shift],
                                   np.take_along_axis(later, earlier, axis=1)])
        shift *= 2
    firsts = np.full((n, 3), np.nan)
    firsts[solved] = branches[np.arange(solved.size), composed[:, 0]]
    guess = out._replace(solutions=firsts[:, np.newaxis, :])
    return _path_seeds(guess, seed)


def _path_seeds(out: IKBatch, seed):
    """
    Return the seeds that follow_path gives each pose from the answers in ``out``.

    (targets (3, N), seeded (N,)): the first solution of the last earlier pose that has one;
    before any, ``seed`` (seeded) or nothing (not seeded: targets 0, as without a seed).
    """
    n = out.count.size
    last_solved = np.where(out.count > 0, np.arange(n), -1)
    np.maximum.accumulate(last_solved, out=last_solved)
    source = np.empty(n, np.intp)
    source[:1] = -1
    source[1:] = last_solved[:-1]                      # the last solved pose *before* i
    from_path = source >= 0
    targets = np.zeros((3, n))
    if seed is not None:
        targets[:] = seed[:, np.newaxis]
    targets[:, from_path] = out.solutions[source[from_path], 0].T
    return targets, from_path | (seed is not None)


_PLUS_MINUS = np.array([[1.0], [-1.0]])


def _solve_chunk(arm: RRPArm, px, py, phi, out: IKBatch, chunk: slice, seeds=None) -> None:
    """
    solve_ik_batch for one chunk, written into ``out[chunk]``.

    ``seeds``: None, or (targets, seeded): targets (3, n) the per-pose seeds [rad, rad, m],
    seeded (n,) bool or None (all): the poses whose branches are ordered by their seed (the
    others have targets 0 for their angles, as without a seed).

    The quantities of solve_ik, in the same operations up to D and d3 (np.cos and np.sin give
    math's values, so statuses and d3 limits are decided exactly as there), with one
    arctangent for both branches, as solve_ik does: in the basis n = (sin phi, -cos phi),
    u = (cos phi, sin phi), the end of link 1 is P - d3 u = h n -+ sqrt(D) u, whose polar angle
    is phi - pi/2 -+ alpha with alpha = atan2(sqrt(D), h) in [0, pi]. Hence
    theta1 = phi - pi/2 -+ alpha and theta2 = pi/2 - (theta1 - phi) = pi +- alpha. Here
    alpha = beta for h >= 0 and pi - beta for h < 0, with the half angle
    beta = 2 atan(sqrt(D) / (a1 + |h|)) (as sqrt(D)^2 + h^2 = a1^2): np.arctan on [0, 1] costs a
    third of np.arctan2 and is well conditioned everywhere, but its last bits differ from
    atan2's, so an angle exactly on a narrower angle limit can be decided differently.
    Both branches are computed at once as rows of (2, n) arrays; an invalid branch is marked
    by NaN, which the comparisons with the limits then reject. Angles are reported in
    (-pi, pi] where the limits allow both ends (pi, not -pi, as solve_ik).
    """
    a1 = arm.a1
    tolerance = arm.singularity_tolerance * a1 * a1
    beyond = phi * phi > PI_SQUARED
    if beyond.any():                                    # phi modulo 2 pi, as solve_ik takes it
        phi = phi.copy()
        phi[beyond] = _remainder(phi[beyond])
    # One test for all three inputs (NaN and inf propagate through the sum); the exact test
    # only when it fails (the sum of huge finite values can overflow too).
    total = px + py
    total += phi
    all_finite = math.isfinite(total.sum())
    cos_phi, sin_phi = np.cos(phi), np.sin(phi)
    p_dot_u = px * cos_phi
    p_dot_u += py * sin_phi
    h = px * sin_phi
    h -= py * cos_phi
    D = np.multiply(h, h)
    np.subtract(a1 * a1, D, D)
    root = np.sqrt(D)                                    # NaN where unreachable (D < 0)
    singular = np.abs(D) <= tolerance
    any_singular = singular.any()
    if any_singular:
        root[singular] = 0.0
    # alpha = beta for h >= 0, pi - beta for h < 0: pi/2 - copysign(pi/2 - beta, h)
    alpha = np.abs(h)
    alpha += a1
    np.divide(root, alpha, alpha)
    np.arctan(alpha, alpha)
    alpha += alpha
    np.subtract(HALF_PI, alpha, alpha)
    np.copysign(alpha, h, alpha)
    np.subtract(HALF_PI, alpha, alpha)
    # d3 = P.u -+ sqrt(D), + branch in row 0
    d3 = np.multiply(_PLUS_MINUS, root)
    d3 += p_dot_u
    if any_singular:
        d3[1, singular] = np.nan                        # a double root is one branch
    theta1_limits, theta2_limits, (d3_lower, d3_upper) = arm.checked_limits
    valid = d3 >= d3_lower
    valid &= d3 <= d3_upper
    base = np.subtract(phi, HALF_PI)
    slots = out.solutions[chunk].transpose(1, 2, 0)     # (2 slots, 3 joints, n)
    if seeds is None and _wide(theta1_limits) and _wide(theta2_limits):
        # Every angle has an equivalent within the limits: only d3 decides, and the equivalent
        # closest to 0 is the wrap into [-pi, pi]. Slot 0 holds the + branch when it is valid,
        # else the - branch; slot 1 the - branch when both are. The slots' values are computed
        # with sign = +1 (+ branch), -1 (- branch) or NaN (empty slot: NaN then propagates to
        # its three values), not selected with masks: sign = num / den with (num, den) =
        # (2a - (a|b), a|b) in slot 0 and (-(a&b), a&b) in slot 1, a and b telling whether the
        # + and - branches are valid (an empty slot is 0/0).
        a, b = valid.view(np.uint8)
        den = np.empty_like(valid, dtype=np.uint8)
        np.bitwise_or(a, b, den[0])
        np.bitwise_and(a, b, den[1])
        count = den[0] + den[1]
        sign = np.negative(den, dtype=float)
        sign[0] += a
        sign[0] += a
        sign /= den
        np.multiply(sign, root, d3)                     # d3 = P.u -+ sqrt(D)
        np.add(d3, p_dot_u, slots[:, 2])
        np.multiply(sign, alpha, d3)                    # theta1 = phi - pi/2 -+ alpha
        np.subtract(base, d3, d3)
        _wrap(d3, slots[:, 0])
        alpha -= PI                                     # theta2 = pi +- alpha, wrapped
        np.multiply(sign, alpha, slots[:, 1])
        for joint in (0, 1):                            # (-pi, pi]: pi, not -pi, on the seam
            angles = slots[:, joint]
            angles[angles == -PI] = PI
    else:
        if seeds is None:
            t1 = t2 = 0.0
        else:
            (t1, t2, t3), seeded = seeds
        theta1, ok = angles_within(base - _PLUS_MINUS * alpha, *theta1_limits, target=t1)
        valid &= ok
        theta2, ok = angles_within(PI + _PLUS_MINUS * alpha, *theta2_limits, target=t2)
        valid &= ok
        valid_plus, valid_minus = valid
        both = valid_plus & valid_minus
        count = valid_plus.view(np.uint8) + valid_minus.view(np.uint8)
        if seeds is None:
            swap = np.zeros_like(both)
        else:
            # seed_distance, in its order of operations, for both branches
            distance = np.abs(theta1 - t1)
            distance += np.abs(theta2 - t2)
            distance += np.abs(d3 - t3)
            swap = both & (distance[1] < distance[0])   # the - branch is closer: first
            if seeded is not None:
                swap &= seeded
        first_plus = valid_plus & ~swap
        for j, values in enumerate((theta1, theta2, d3)):
            slots[0, j] = np.where(first_plus, values[0], np.where(valid_minus, values[1], np.nan))
            slots[1, j] = np.where(both, np.where(swap, values[0], values[1]), np.nan)
    out.count[chunk] = count
    # SOLVED 0, UNREACHABLE 1, OUT_OF_LIMITS 2, INVALID_INPUT 3; unreachable and invalid poses
    # have no branch: 2 (no branch) - 1 (unreachable).
    status = out.status[chunk]
    np.multiply(count == 0, np.uint8(2), status)
    status -= (D < -tolerance).view(np.uint8)
    np.multiply(D, 4.0, out.discriminant[chunk])
    np.maximum(out.discriminant[chunk], MOST_NEGATIVE, out=out.discriminant[chunk])
    out.singular[chunk] = singular
    if not all_finite:
        invalid = ~(np.isfinite(px) & np.isfinite(py) & np.isfinite(phi))
        status[invalid] = IKStatus.INVALID_INPUT
        out.discriminant[chunk][invalid] = np.nan


def _wide(limits) -> bool:
    """Angle limits that contain [-pi, pi]: every angle has an equivalent within them."""
    return limits[0] <= -math.pi and limits[1] >= math.pi


def _remainder(angle: np.ndarray) -> np.ndarray:
    """math.remainder(angle, 2 pi) elementwise: exact, in [-pi, pi] (NaN for +-inf)."""
    rest = np.fmod(angle, TWO_PI)                       # exact, in (-2 pi, 2 pi)
    rest -= TWO_PI * (rest > PI)                        # exact too (Sterbenz)
    rest += TWO_PI * (rest < -PI)
    # A tie (rest = +-pi) goes, as in math.remainder, to the even multiple of 2 pi: flip the
    # sign where the truncated multiple is odd, i.e. where fmod(angle, 4 pi) is beyond 2 pi.
    tie = np.abs(rest) == PI
    if tie.any():
        odd = np.abs(np.fmod(angle[tie], 2.0 * TWO_PI)) > TWO_PI
        rest[tie] = np.where(odd, -rest[tie], rest[tie])
    return rest


def _wrap(angle: np.ndarray, out: np.ndarray) -> None:
    """``angle`` moved into [-pi, pi] by a multiple of 2 pi, written to ``out``."""
    turns = np.multiply(angle, 1.0 / TWO_PI)
    np.rint(turns, turns)
    turns *= TWO_PI
    np.subtract(angle, turns, out)


def angles_within(angle: np.ndarray, lower: float, upper: float, target=0.0):
    """
    Vectorised :func:`angle_within`: (angles moved into [lower, upper], mask of success).

    The same operations as angle_within, so the same equivalent for the same angle and target.
    """
    k_lower = np.ceil((lower - angle) / TWO_PI)
    k_upper = np.floor((upper - angle) / TWO_PI)
    ok = k_lower <= k_upper
    k_near = np.floor((target - angle) / TWO_PI)
    # np.minimum/np.maximum: np.clip does the same but costs several times more per call.
    below = angle + np.minimum(np.maximum(k_near, k_lower), k_upper) * TWO_PI
    above = angle + np.minimum(np.maximum(k_near + 1.0, k_lower), k_upper) * TWO_PI
    best = np.where(np.abs(above - target) <= np.abs(below - target), above, below)
    return np.minimum(np.maximum(best, lower), upper), ok
