# SPDX-License-Identifier: Apache-2.0
"""
Velocities and accelerations of a stream of joint states, by backward differences.

A sensor_msgs/JointState carries positions and (optionally) velocities, never accelerations.
``StreamEstimator`` turns consecutive samples (time, positions, velocities or None) into
(velocities, accelerations, acceleration_estimated):

- with velocities:    q̇_k = the given velocities,            q̈_k = (q̇_k − q̇_{k−1}) / Δt;
- without (None):     q̇_k = (q_k − q_{k−1}) / Δt,             q̈_k = (q̇_k − q̇_{k−1}) / Δt,
  with Δt = t_k − t_{k−1}, the difference of the samples' own times (not of arrival times).

Streams. A sample continues the current stream when 0 < Δt <= max_dt. It starts a new stream
when it is the first one, when Δt > max_dt (a gap: the old samples say nothing about now), or
when Δt <= 0 (time went backwards or repeated: a replayed log, a restarted publisher, a
duplicate; differencing across it would be meaningless or divide by zero). The first sample of
a stream has q̈ = 0 and acceleration_estimated False.

Without velocities a difference of positions needs one previous sample of the stream, and an
acceleration needs two: the first sample of such a stream has q̇ = 0 (unknown) and q̈ = 0, the
second has the differenced q̇ but still q̈ = 0, not estimated (differencing it against the
first sample's placeholder q̇ = 0 would be wrong), the third and later have q̈ estimated. In
general q̈ is estimated exactly when the previous sample of the stream had a known velocity
(given, or differenced), so streams that switch between the two forms stay correct.

Continuous joints (``wrap``): a JointState may report such an angle in (−π, π] (or any
other range), so that it jumps by 2π when the joint turns past ±π. For the joints marked in
``wrap``, a difference of positions is taken modulo 2π, into [−π, π]: the velocity across the
jump is the joint's, not 2π/Δt. (A true turn of more than π between two samples cannot be told
from a wrap; at 1 kHz that is 3,000 rad/s.)

Accuracy on a smooth trajectory (Taylor expansion at t_k):
- given velocities:   q̈ error = (Δt/2)·q⃛ + O(Δt²);
- from positions:     q̇ error = (Δt/2)·q̈ + O(Δt²),  q̈ error = Δt·q⃛ + O(Δt²)
  (the second difference (q_k − 2 q_{k−1} + q_{k−2}) / Δt² is centred at t_{k−1}).

Times are integer nanoseconds (a ROS stamp is sec·10⁹ + nanosec). A float number of seconds
since 1970 resolves only about 0.24 µs, which at 1 kHz is a 2.4·10⁻⁴ relative error in Δt and,
differenced twice from positions, a large error in q̈; integer nanoseconds are exact.
Floats are accepted too (same unit, nanoseconds). ``max_dt`` is in seconds.

Pure Python, no ROS import, one ``update`` call per message (a few microseconds).
"""
import math
from typing import NamedTuple, Optional, Sequence, Tuple

TAU = 2.0 * math.pi


class Estimate(NamedTuple):
    """What the stream says at one sample (the joint order of the input)."""

    velocity: Tuple[float, ...]          # q̇ [unit/s]: given, or differenced from positions
    acceleration: Tuple[float, ...]      # q̈ [unit/s²]: differenced, or zeros when not estimated
    acceleration_estimated: bool         # False on the first sample(s) of a stream: q̈ = 0


def check_max_dt(max_dt) -> float:
    """``max_dt`` as a float, or ValueError unless it is a finite number > 0 [s]."""
    if isinstance(max_dt, bool) or not isinstance(max_dt, (int, float)):
        raise ValueError(f'max_dt must be a real number of seconds, got {max_dt!r}')
    max_dt = float(max_dt)
    if not (math.isfinite(max_dt) and max_dt > 0.0):
        raise ValueError(f'max_dt must be finite and > 0 s, got {max_dt}')
    return max_dt


class StreamEstimator:
    """
    Backward-difference estimator of q̇ and q̈ over one stream of samples at a time.

    ``update(t_ns, positions, velocities=None)`` for each sample, in arrival order; the caller
    validates samples first (finite values; a wrong number of joints raises ValueError): a
    sample that is not passed to ``update`` neither restarts the stream nor takes part in any
    difference.

    Examples
    --------
    >>> estimator = StreamEstimator(max_dt=0.1, size=1)
    >>> estimator.update(0, [0.0], [1.0])             # first sample: no acceleration yet
    Estimate(velocity=(1.0,), acceleration=(0.0,), acceleration_estimated=False)
    >>> estimator.update(10_000_000, [0.01], [1.5])   # 10 ms later: (1.5 - 1.0) / 0.01
    Estimate(velocity=(1.5,), acceleration=(50.0,), acceleration_estimated=True)

    """

    __slots__ = ('_max_dt', '_max_dt_ns', '_size', '_zeros', '_wrap',
                 '_t', '_q', '_qd', '_qd_known', '_before', 'streams')

    def __init__(self, max_dt: float, size: int = 3, wrap: Optional[Sequence[bool]] = None):
        """
        Start with no stream.

        ``max_dt`` [s]: the longest gap that still continues a stream; ``size`` joints;
        ``wrap``: per joint, True for an angle whose differences are taken modulo 2π (a
        continuous joint), None when no joint wraps.
        """
        self.streams = 0                 # streams started (the first sample, gaps, resets)
        self.max_dt = max_dt
        self.reset(size, wrap)

    @property
    def max_dt(self) -> float:
        """
        Return the longest Δt [s] between two samples of one stream.

        It may be changed at any time.
        """
        return self._max_dt

    @max_dt.setter
    def max_dt(self, value: float) -> None:
        value = check_max_dt(value)
        self._max_dt = value
        self._max_dt_ns = value * 1e9

    def reset(self, size: Optional[int] = None, wrap: Optional[Sequence[bool]] = None) -> None:
        """
        Forget the stream: the next sample starts a new one.

        With ``size``, the samples are of other joints from now on: ``size`` of them, ``wrap``
        as for the constructor. Without, the joints stay as they were (``wrap`` is ignored).
        """
        if size is not None:
            wrap = tuple(bool(w) for w in wrap) if wrap is not None else None
            if wrap is not None and len(wrap) != size:
                raise ValueError(f'wrap has {len(wrap)} values for {size} joints')
            self._size = size
            self._zeros = (0.0,) * size
            self._wrap = wrap if wrap is not None and any(wrap) else None
        self._t = None
        self._q = None
        self._qd = None
        self._qd_known = False
        self._before = None

    def update(self, t_ns, position: Sequence[float],
               velocity: Optional[Sequence[float]] = None) -> Estimate:
        """Add the sample at time ``t_ns`` [ns]; its (velocity, acceleration, estimated)."""
        if len(position) != self._size or (velocity is not None and len(velocity) != self._size):
            raise ValueError(f'expected {self._size} positions and velocities')
        position = tuple(position)
        self._before = (self._t, self._q, self._qd, self._qd_known, self.streams)
        previous_t = self._t
        zeros = self._zeros
        if previous_t is not None:
            dt_ns = t_ns - previous_t
            continues = 0 < dt_ns <= self._max_dt_ns
        else:
            continues = False
        if continues:
            inv_dt = 1e9 / dt_ns
            if velocity is None:
                wrap = self._wrap
                if wrap is None:
                    velocity = tuple([(a - b) * inv_dt for a, b in zip(position, self._q)])
                else:
                    velocity = tuple([(math.remainder(a - b, TAU) if w else a - b) * inv_dt
                                      for a, b, w in zip(position, self._q, wrap)])
            else:
                velocity = tuple(velocity)
            if self._qd_known:
                acceleration = tuple([(a - b) * inv_dt for a, b in zip(velocity, self._qd)])
                estimated = True
            else:
                acceleration, estimated = zeros, False
            self._qd_known = True
        else:   # first sample of a new stream
            self.streams += 1
            if velocity is None:
                velocity, self._qd_known = zeros, False
            else:
                velocity, self._qd_known = tuple(velocity), True
            acceleration, estimated = zeros, False
        self._t = t_ns
        self._q = position
        self._qd = velocity
        return Estimate(velocity, acceleration, estimated)

    def undo(self) -> None:
        """
        Forget the last ``update``: the stream is as it was before it.

        For a sample that is refused after its estimate (e.g. its dynamics are not finite): it
        then takes no part in any difference, like a sample never passed to ``update``.
        """
        if self._before is not None:
            self._t, self._q, self._qd, self._qd_known, self.streams = self._before
            self._before = None
