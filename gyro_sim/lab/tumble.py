"""
Tumble test: the trimmed zero-rate output with 1 g along +-E1, +-E2, +-E3, and its slopes.

:func:`electronics.tumble` holds the part still in the six orientations (the full model's
steady response, trimmed as calibrated at 1 g on E3); the g-sensitivity is the slope
``(bias(+g) - bias(-g)) / 2g`` per sensed axis and direction of g, here also in the units
datasheets use (deg/s per g), beside the leading-order closed forms of
:func:`gyro_sim.model.imperfections.closed_forms`. The g^2 sensitivity is the curvature of the
bias in the specific force, as a centrifuge measures it: the zero-rate output at ``+-1``,
``+-2`` and ``+-3 g`` along each axis (:func:`loops.steady_reading`, the part's loops settled
under each) fitted by ``b0 + b1 a + b2 a^2`` (least squares); ``b2`` per sensed axis and
direction, with the fit's one-sigma interval (its residual: the higher orders, and the steady
responses' round-off where the curvature is nil).
"""

import math
from typing import NamedTuple

import numpy as np

from gyro_sim.lab.options import Options
from gyro_sim.model import electronics, imperfections, loops
from gyro_sim.model.params import Config, STANDARD_GRAVITY

#: The centrifuge's specific forces along each axis, in g.
G_LEVELS = (-3.0, -2.0, -1.0, 1.0, 2.0, 3.0)


class TumbleResult(NamedTuple):
    """Tumble results (SI; the deg/s per g copy for the datasheet)."""

    bias: np.ndarray                  # (3, 2, 2) rad/s: [axis of g, +g/-g, sensed axis]
    quadrature: np.ndarray            # (3, 2, 2) rad
    g_sensitivity: np.ndarray         # (2, 3) rad/s per m/s^2: sensed axis x direction of g
    g_sensitivity_deg: np.ndarray     # (2, 3) deg/s per g
    closed_form: np.ndarray           # (2, 3) rad/s per m/s^2, leading order
    quadrature_per_g: np.ndarray      # (2, 3) rad per m/s^2
    g2_sensitivity: np.ndarray        # (2, 3) rad/s per (m/s^2)^2
    g2_error: np.ndarray              # (2, 3) its one-sigma error, the fit's


def g2_sensitivity(config: Config) -> tuple[np.ndarray, np.ndarray]:
    """Return the bias curvature in the specific force and its error: axis x g, SI."""
    part = electronics.calibrate(config)
    accelerations = np.array(G_LEVELS) * STANDARD_GRAVITY
    curvature, error = np.empty((2, 3)), np.empty((2, 3))
    for axis in range(3):
        biases = []
        for a in accelerations:
            force = [0.0, 0.0, 0.0]
            force[axis] = float(a)
            biases.append(loops.steady_reading(config, part, force_si=tuple(force)).rates)
        for k in (0, 1):
            coeffs, cov = np.polyfit(accelerations, np.array(biases)[:, k], 2, cov=True)
            curvature[k, axis], error[k, axis] = coeffs[0], math.sqrt(max(cov[0, 0], 0.0))
    return curvature, error


def tumble(config: Config, options: Options) -> TumbleResult:
    """Run the tumble test and the centrifuge's g^2 on ``config`` (full model, steady)."""
    t = electronics.tumble(config)
    closed = np.array(imperfections.closed_forms(config)['bias g-sensitivity (rad/s per m/s^2)'])
    return TumbleResult(t.bias, t.quadrature, t.bias_per_g,
                        t.bias_per_g * STANDARD_GRAVITY * 180 / math.pi, closed,
                        t.quadrature_per_g, *g2_sensitivity(config))
