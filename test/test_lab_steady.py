"""
The lab's steady-state procedures (rate table, tumble, temperature sweep), known answers.

Exact readout algebra, and the leading-order closed forms of ``gyro_sim.model.imperfections``
(g-sensitivity) and ``gyro_sim.model.temperature`` (temperature coefficients) within 5 %.
"""

from dataclasses import replace
import math

import numpy as np
import pytest

from gyro_sim.errors import ConfigError
from gyro_sim.lab import rate_table, temperature_sweep, tumble
from gyro_sim.lab.options import QUICK
from gyro_sim.model import electronics, loops
from gyro_sim.model.params import Config, config_from_dict
from gyro_sim.resources import load_config

BASE = load_config('default')


def imperfect(config: Config = BASE, **values) -> Config:
    return replace(config, imperfections=replace(config.imperfections, **values))


def tracking(config: Config, mode: str) -> Config:
    data = config.to_dict()
    data['drive']['tracking'] = mode
    return config_from_dict(data)


def test_a_phase_error_leaves_the_chains_scale_factor_at_the_calibrations_and_symmetric():
    """The factory measures the gain through the shifted demodulator: the chain reads 1."""
    e = 5e-3
    table = rate_table.rate_table(imperfect(demodulation_phase_error=e),
                                  replace(QUICK, full_scale=1.0))
    assert table.rated_range == 1.0
    np.testing.assert_allclose(table.scale_factor, 1.0, atol=2e-5)
    np.testing.assert_allclose(table.small_rate_scale_factor, math.cos(e), rtol=1e-5)
    np.testing.assert_allclose(table.asymmetry, 0.0, atol=1e-4)
    assert np.all(table.nonlinearity < 1e-3)


def test_rate_table_cross_axis_of_a_pickoff_angle_is_its_tangent_times_the_gain_ratio():
    """Axis 1 reads ``cos g G1 + sin g G2`` per unit rates: ``tan g Re(G2 conj G1) / |G1|^2``."""
    g = 2e-3
    table = rate_table.rate_table(imperfect(pickoff_angle=g), replace(QUICK, full_scale=1.0))
    ideal = electronics.calibrate(BASE)
    g1, g2 = ideal.g1, ideal.g2
    expected = 100 * math.tan(g) * np.array([(g2 * np.conj(g1)).real / abs(g1) ** 2,
                                             -(g1 * np.conj(g2)).real / abs(g2) ** 2])
    np.testing.assert_allclose(table.cross_axis, expected, rtol=1e-3)


def test_the_range_ends_where_the_scale_factor_has_fallen_by_the_range_falloff():
    table = rate_table.rate_table(BASE, QUICK)
    part = electronics.calibrate(BASE)
    falloff = []
    for axis in (0, 1):
        om = np.zeros(3)
        om[axis] = table.mechanical_range
        falloff.append(1 - loops.steady_reading(BASE, part, om).rates[axis]
                       / table.mechanical_range)
    # the first axis to fall so far ends it, within the bisection's precision (~ rate^2)
    limit = rate_table.RANGE_FALLOFF
    assert limit / (1 + rate_table.RANGE_PRECISION) ** 2 < max(falloff) <= limit
    # the falloff over -FS..FS: a few hundredths of a percent of FS from the best-fit line
    assert np.all((table.nonlinearity > 0.005) & (table.nonlinearity < 0.1))


def test_a_quantized_output_caps_the_range_at_the_16_bit_code():
    data = BASE.to_dict()
    data['readout']['resolution'] = 1e-4
    table = rate_table.rate_table(config_from_dict(data), QUICK)
    assert table.full_scale == pytest.approx(32767e-4)
    assert table.mechanical_range > table.full_scale
    assert table.rated_range == table.full_scale  # no rated range configured


def test_the_rated_range_is_the_tables_span_and_the_whole_chain_saturates_past_the_code():
    data = BASE.to_dict()
    data['readout'].update({'resolution': 1e-4, 'rated_range': 1.0})
    table = rate_table.rate_table(config_from_dict(data), QUICK)
    assert table.rated_range == 1.0 and table.rates[-1] == 1.0
    assert np.all(table.nonlinearity < 1e-3)  # the LSB's rounding averages out over a dwell
    data['readout']['rated_range'] = 4.0  # past the 3.28 rad/s code limit: clipped there
    table = rate_table.rate_table(config_from_dict(data), QUICK)
    assert np.all(table.nonlinearity > 5.0)
    assert np.abs(table.readings[0, :, 0]).max() == pytest.approx(table.full_scale, rel=1e-3)


def test_the_rated_range_is_validated_at_load():
    data = BASE.to_dict()
    data['readout']['rated_range'] = -1.0
    with pytest.raises(ConfigError, match='readout.rated_range'):
        config_from_dict(data)


def test_the_misalignment_is_the_sensed_axis_angle_from_its_package_axis():
    table = rate_table.rate_table(load_config('fabricated'), QUICK)
    s = table.sensitivity
    np.testing.assert_allclose(table.misalignment[0], math.atan2(math.hypot(s[0, 1], s[0, 2]),
                                                                s[0, 0]))
    np.testing.assert_allclose(table.cross_axis, 100 * np.array([s[0, 1] / s[0, 0],
                                                                 s[1, 0] / s[1, 1]]))
    np.testing.assert_allclose(table.normal_rate, 100 * s[:, 2] / np.diag(s[:, :2]))
    # the in-plane cross-axis sensitivity of about 1 % is most of it
    assert np.all(table.misalignment > 0.9 * np.abs(table.cross_axis) / 100)


def test_the_centrifuges_g2_is_the_bias_curvature_at_zero_g():
    config = load_config('fabricated')
    result = tumble.tumble(config, QUICK)
    part = electronics.calibrate(config)
    g = 9.80665

    def bias(force):
        return part.read(*electronics.zero_rate_response(config, force)[:2])[0][0]
    curvature = (bias((0.0, 0.0, g)) + bias((0.0, 0.0, -g)) - 2 * bias((0.0, 0.0, 0.0))) / (
        2 * g**2)
    np.testing.assert_allclose(result.g2_sensitivity[:, 2], curvature, rtol=0.1)
    assert np.all(np.abs(result.g2_sensitivity[:, 2]) > 10 * result.g2_error[:, 2])
    # along E1 and E2 (in the rotor's plane) four orders of magnitude less
    g2 = np.abs(result.g2_sensitivity)
    assert np.all(g2[:, :2] < 1e-4 * g2[:, 2:])


def test_tumble_g_sensitivity_matches_the_closed_form():
    """A mass offset along e2 and E3 (along e1 two first-order terms nearly cancel)."""
    result = tumble.tumble(imperfect(mass_offset=(0.0, -3e-8, 2e-8)), QUICK)
    measured, closed = result.g_sensitivity, result.closed_form
    for j, i in ((0, 1), (0, 2), (1, 0)):
        assert measured[j, i] == pytest.approx(closed[j, i], rel=0.05)
    assert abs(measured[1, 2]) < 1e-3 * abs(measured[1, 0])
    np.testing.assert_allclose(result.g_sensitivity_deg,
                               measured * 9.80665 * 180 / math.pi)


def _sweep(config: Config, temperatures=QUICK.temperatures):
    return temperature_sweep.temperature_sweep(config, replace(QUICK, temperatures=temperatures))


def test_temperature_coefficients_match_the_closed_forms():
    """The fabricated part, its drive tracking the resonance: nearly straight over -40..85 C."""
    sweep = _sweep(load_config('fabricated'))
    closed = sweep.closed_form
    np.testing.assert_allclose(sweep.scale_factor_tc, closed.scale_factor, rtol=0.05)
    np.testing.assert_allclose(sweep.bias_tc, closed.bias, rtol=0.05)
    assert np.all(sweep.bias[sweep.temperature == 25.0] == 0.0)  # trimmed at T0


def test_with_a_fixed_drive_the_closed_forms_are_the_slopes_at_the_reference():
    """The curves bend (the resonance moves away from the drive): the slope near T0 agrees."""
    config = tracking(load_config('fabricated'), 'fixed')
    near = _sweep(config, (20.0, 30.0))
    np.testing.assert_allclose(near.scale_factor_tc, near.closed_form.scale_factor, rtol=0.05)
    np.testing.assert_allclose(near.bias_tc, near.closed_form.bias, rtol=0.05)
    wide = _sweep(config)
    assert np.all(wide.scale_factor_excursion > 0.3)  # 30 % over -40..85 C
