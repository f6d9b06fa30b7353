"""
The reproducibility contract: when replayed outputs match the ones a recording holds.

Same machine and stack: bit for bit (``exact``). Across machines, OpenBLAS picks its kernels
by CPU, the model's set-up (calibration, slow-flow coefficients) moves in its last bits and
the trajectories carry that. There a value matches when it deviates from the recorded one by
at most ``RELATIVE_TOLERANCE`` times the scale of its quantity: the largest magnitude the
recording holds of that quantity (rates, tilt angles, bounce, each rate variance), so the
test is relative to each signal's size, yet a quantity that sits near zero (quadrature, a
cross-axis error) is measured against its kind's scale, not its own. docs/reproducibility.md
derives the tolerance from the measured conditioning of the model.

Main names: :class:`Check` (pairs recorded and replayed outputs, in order, per topic) and
:func:`output_values` (a message's compared values).
"""

from collections import deque
from dataclasses import dataclass

from geometry_msgs.msg import Vector3Stamped
import numpy as np
from sensor_msgs.msg import Imu

from gyro_sim.bag import topics

#: Largest deviation accepted across machines, relative to each quantity's scale.
RELATIVE_TOLERANCE = 1e-6

#: Per output topic, the quantity of each value :func:`output_values` returns.
QUANTITIES: dict[str, tuple[str, ...]] = {
    topics.OUTPUT_GYRO_IMU: ('rate',) * 3 + tuple(f'rate variance {i}' for i in range(9)),
    topics.OUTPUT_TILT: ('tilt angle', 'tilt angle', 'bounce'),
    topics.OUTPUT_QUADRATURE: ('tilt angle',) * 3,
    topics.OUTPUT_RATE_ERROR: ('rate',) * 3,
}


def quantities(output_topics: dict[str, str]) -> dict[str, tuple[str, ...]]:
    """Return :data:`QUANTITIES` for outputs named like the node's (an assembly's: by suffix)."""
    by_name = {topic.rsplit('/', 1)[1]: q for topic, q in QUANTITIES.items()}
    return {topic: by_name[topic.rsplit('/', 1)[1]] for topic in output_topics}


def output_values(msg: Imu | Vector3Stamped) -> np.ndarray:
    """Return the values of an output message that the check compares (SI)."""
    if isinstance(msg, Imu):
        v = msg.angular_velocity
        return np.array([v.x, v.y, v.z, *msg.angular_velocity_covariance])
    return np.array([msg.vector.x, msg.vector.y, msg.vector.z])


@dataclass
class TopicResult:
    """The check of one output topic."""

    recorded: int               # messages recorded
    replayed: int               # messages replayed
    identical: int              # pairs equal bit for bit, stamps included
    stamps_equal: bool          # every pair has the same stamp
    max_deviation: float        # largest |replayed - recorded| of a value, SI
    max_relative: float         # the same over each value's quantity scale
    passed: bool


class Check:
    """Recorded (side 0) and replayed (side 1) outputs, paired in order per topic."""

    def __init__(self, topic_quantities: dict[str, tuple[str, ...]] | None = None) -> None:
        #: Per output topic compared, the quantity of each value (default: the node's).
        self.quantities = QUANTITIES if topic_quantities is None else topic_quantities
        self._pending = {t: (deque(), deque()) for t in self.quantities}
        self._counts = {t: [0, 0] for t in self.quantities}
        self._identical = dict.fromkeys(self.quantities, 0)
        self._stamp_mismatches = dict.fromkeys(self.quantities, 0)
        self._deviation = {t: np.zeros(len(q)) for t, q in self.quantities.items()}
        self._magnitude = {t: np.zeros(len(q)) for t, q in self.quantities.items()}

    def add(self, topic: str, side: int, stamp_ns: int, values: np.ndarray) -> None:
        """Add one output of ``topic``: recorded (``side`` 0) or replayed (1)."""
        self._counts[topic][side] += 1
        if side == 0:
            np.fmax(self._magnitude[topic], np.abs(values), out=self._magnitude[topic])
        recorded, replayed = self._pending[topic]
        (recorded, replayed)[side].append((stamp_ns, values))
        while recorded and replayed:
            (s0, v0), (s1, v1) = recorded.popleft(), replayed.popleft()
            self._stamp_mismatches[topic] += s0 != s1
            self._identical[topic] += s0 == s1 and v0.tobytes() == v1.tobytes()
            deviation = np.abs(v0 - v1)
            deviation[np.isnan(v0) & np.isnan(v1)] = 0.0  # NaN in both: reproduced
            deviation[np.isnan(deviation)] = np.inf       # NaN in one: a deviation
            np.maximum(self._deviation[topic], deviation, out=self._deviation[topic])

    def scales(self) -> dict[str, float]:
        """Return each quantity's scale: its largest recorded magnitude."""
        scales: dict[str, float] = {}
        for topic, quantities in self.quantities.items():
            for quantity, magnitude in zip(quantities, self._magnitude[topic]):
                scales[quantity] = max(scales.get(quantity, 0.0), float(magnitude))
        return scales

    def results(self, complete: bool, rtol: float | None) -> dict[str, TopicResult]:
        """
        Judge each topic: bit for bit when ``rtol`` is None, else within ``rtol`` of scale.

        A truncated recording (``complete`` False) may lack the outputs of its last inputs:
        replayed outputs past the last recorded one are then not compared.
        """
        scales = self.scales()
        results = {}
        for topic, quantities in self.quantities.items():
            recorded, replayed = self._counts[topic]
            deviation = self._deviation[topic]
            scale = np.array([scales[q] for q in quantities])
            with np.errstate(divide='ignore', invalid='ignore'):
                relative = np.where(deviation == 0.0, 0.0, deviation / scale)
            counts_ok = recorded == replayed or (not complete and recorded < replayed)
            stamps_equal = not self._stamp_mismatches[topic]
            compared = min(recorded, replayed)
            if rtol is None:
                values_ok = self._identical[topic] == compared
            else:
                values_ok = bool(np.all(relative <= rtol))
            results[topic] = TopicResult(
                recorded, replayed, self._identical[topic], stamps_equal,
                float(deviation.max()), float(relative.max()),
                counts_ok and stamps_equal and values_ok)
        return results
