"""
Force rebalance (docs/loops.md, "Force rebalance"): the sense channel's PI on all three models.

The fabricated part without noise and readout filter (the mechanics), the loop at 100 Hz: a
1 rad/s step about E1 after the loop settles at rest, and a rate table, through the emulator.
"""

import copy
import math

import numpy as np
import pytest
from scipy.optimize import curve_fit
import yaml

from gyro_sim import resources
from gyro_sim.model import loops, params
from gyro_sim.model.emulator import Emulator
from gyro_sim.resources import load_config

BANDWIDTH_HZ = 100.0
STEP_AT = 0.15   # s: the loop settled at rest (the cancelled envelope modes decay at 64 /s)
END = 0.2        # s
FS = 20000.0     # Hz, input rate
G = 9.80665


def fabricated_mapping() -> dict:
    """Return the fabricated part without its noise and readout filter: the mechanics."""
    data = yaml.safe_load((resources.config_dir() / 'fabricated.yaml').read_text())
    data.pop('noise')
    data.pop('readout')
    return data


def rebalanced_config(bandwidth_hz: float = BANDWIDTH_HZ, **sense) -> params.Config:
    data = fabricated_mapping()
    data['electronics'] = {'sense': {'mode': 'force_rebalance', 'bandwidth_hz': bandwidth_hz,
                                     **sense}}
    return params.config_from_dict(data)


def step_response(config: params.Config, model: str) -> tuple[np.ndarray, np.ndarray]:
    """Return (time after the step (s), rate 1 read (rad/s)) of a 1 rad/s step about E1."""
    t = np.arange(0.0, END, 1 / FS)
    w = np.zeros((t.size, 3))
    w[t >= STEP_AT, 0] = 1.0
    f = np.zeros((t.size, 3))
    f[:, 2] = G
    rate = Emulator(config, model).run(t, w, f).rate[:, 0]
    after = t >= STEP_AT
    return t[after] - STEP_AT, rate[after]


def first_order_hz(t: np.ndarray, r: np.ndarray) -> float:
    """Least-squares bandwidth (Hz) of ``1 - exp(-2 pi f t)`` over five time constants."""
    sel = t < 5 / (2 * math.pi * BANDWIDTH_HZ)
    (f,), _ = curve_fit(lambda tt, f: 1 - np.exp(-2 * math.pi * f * tt), t[sel], r[sel],
                        p0=[BANDWIDTH_HZ])
    return float(f)


@pytest.fixture(scope='module')
def steps() -> dict:
    config = rebalanced_config()
    return {model: step_response(config, model) for model in ('full', 'slow')}


@pytest.mark.parametrize('model', ['full', 'slow'])
def test_step_is_first_order_at_the_bandwidth(steps, model):
    t, rate = steps[model]
    r = rate / rate[-1]
    assert r.max() - 1 < 0.05
    assert first_order_hz(t, r) == pytest.approx(BANDWIDTH_HZ, rel=0.05)
    assert rate[-1] == pytest.approx(1.0, abs=1e-3)  # the closed-loop calibration


def test_open_loop_step_overshoots():
    """The same step open loop rings at the drive-to-tilt beat: what the loop removes."""
    t, rate = step_response(params.config_from_dict(fabricated_mapping()), 'slow')
    assert rate.max() / rate[-1] - 1 > 0.5


def test_slow_follows_full(steps):
    (_, full), (_, slow) = steps['full'], steps['slow']
    assert np.abs(slow - full).max() < 0.02 * abs(full[-1])


def test_cubic_steps_too():
    t, rate = step_response(rebalanced_config(), 'cubic')
    r = rate / rate[-1]
    assert r.max() - 1 < 0.05
    assert first_order_hz(t, r) == pytest.approx(BANDWIDTH_HZ, rel=0.05)


@pytest.mark.parametrize('rate', [1.0, -1.0, 10.0, -10.0])
def test_rate_table(rate):
    """Constant rates about E1 and E2 read within 1e-3 after the closed-loop calibration."""
    config = rebalanced_config()
    t = np.arange(0.0, 0.15, 1 / 5000.0)
    for axis in (0, 1):
        w = np.zeros((t.size, 3))
        w[:, axis] = rate
        f = np.zeros((t.size, 3))
        f[:, 2] = G
        read = Emulator(config, 'slow').run(t, w, f).rate
        late = t > 0.13
        assert read[late, axis].mean() == pytest.approx(rate, rel=1e-3)
        assert abs(read[late, 1 - axis].mean()) < 1e-3 * abs(rate)


def test_calibration_per_unit_command():
    """The factory's rate per unit command at the reference temperature (docs/loops.md)."""
    scale = loops.rebalance_calibration(rebalanced_config().reference()).scale
    assert scale[0] == pytest.approx(-64.4977, rel=1e-4)


def test_bandwidth_above_the_bound_refused():
    drive_hz = params.config_from_dict(fabricated_mapping()).w_d / (2 * math.pi)
    with pytest.raises(params.ConfigError, match=r'electronics\.sense\.bandwidth_hz'):
        rebalanced_config(1.01 * 0.01 * drive_hz)


def test_with_nulling_refused():
    data = fabricated_mapping()
    data['electronics'] = {'sense': {'mode': 'force_rebalance', 'bandwidth_hz': 100.0},
                           'quadrature_nulling': {'enabled': True, 'bandwidth_hz': 5.0}}
    with pytest.raises(params.ConfigError,
                       match=r'electronics\.sense\.mode.*electronics\.quadrature_nulling'):
        params.config_from_dict(copy.deepcopy(data))


def test_rebalanced_preset():
    """config/rebalanced.yaml: the fabricated part with force rebalance at 100 Hz, no nulling."""
    config = load_config('rebalanced')
    fabricated = load_config('fabricated')
    assert config.electronics.sense.mode == 'force_rebalance'
    assert config.electronics.sense.bandwidth_hz == BANDWIDTH_HZ
    assert not config.electronics.quadrature_nulling.enabled
    assert config.imperfections == fabricated.imperfections


@pytest.mark.parametrize('rate, force', [((0.3, -0.2, 0.0), (0.0, 0.0, G)),
                                         ((0.0, 0.0, 0.0), (0.0, G, 0.0))])
def test_steady_readings_are_what_the_running_part_reads(rate, force):
    """The lab's steady procedures (loops.steady_reading) read what the emulator settles to."""
    config = rebalanced_config()
    t = np.arange(0.0, 0.3, 1 / 5000.0)
    w, f = np.tile(rate, (t.size, 1)), np.tile(force, (t.size, 1))
    emulator = Emulator(config, 'full')
    read = emulator.run(t, w, f).rate[t > 0.25].mean(axis=0)  # settled
    steady = loops.steady_reading(config, loops.electronics.calibrate(config), rate, force)
    np.testing.assert_allclose(read, steady.rates, atol=2e-11 + 1e-7 * np.abs(rate).max())
    np.testing.assert_allclose(steady.quadrature, 0.0, atol=1e-12)  # the command nulls it
    # the diagnostics' command is the one the procedure settles (at zero rate: the trim)
    states = emulator.loop_states()
    command = [states[f'rebalance {name}'] for name in ('v_c1', 'v_c2', 'v_s1', 'v_s2')]
    settled = loops.settled_v(config, rate, force_si=force)
    np.testing.assert_allclose(command, settled, rtol=1e-6)
    assert states['rebalance residual (rad)'] < 1e-9


def test_the_steady_procedures_read_the_command():
    """Tumble, nonlinearity table, temperature sweep on the rebalanced part: the loop's figures."""
    from gyro_sim.lab.options import QUICK
    from gyro_sim.lab.temperature_sweep import temperature_sweep
    from gyro_sim.model import electronics

    config = rebalanced_config()
    open_loop = params.config_from_dict(fabricated_mapping())
    tumbled, opened = electronics.tumble(config), electronics.tumble(open_loop)
    np.testing.assert_allclose(tumbled.bias[2, 0], 0.0, atol=1e-9)  # the factory's trim
    np.testing.assert_allclose(tumbled.quadrature, 0.0, atol=1e-12)
    assert np.abs(tumbled.bias_per_g).max() > 0  # the mass offset's torque, read by the loop
    assert not np.allclose(tumbled.bias_per_g, opened.bias_per_g, rtol=0.01)
    for _, one, two, tilt in electronics.nonlinearity_table(config, rates=(1.0, 100.0)):
        assert one == pytest.approx(1.0, abs=1e-3) and two == pytest.approx(1.0, abs=1e-3)
        assert tilt < 1e-3  # the loop holds the rotor level
    sweep = temperature_sweep(config, QUICK)
    np.testing.assert_allclose(sweep.scale_factor[sweep.temperature == sweep.reference],
                               1.0, atol=1e-6)
    assert np.all(np.isfinite(sweep.bias_tc))


def test_model_only_run_refuses_it():
    from gyro_sim.model import simulate

    with pytest.raises(ValueError, match='carries no electronics loop'):
        simulate.run(rebalanced_config(), None, 0.01, 1000.0)


def test_temperature_coefficients_are_the_electrodes_and_the_damping_couplings():
    """
    Scale factor ``w_d(T) / e(T)``, raw bias ``h w_t w_d / (Q e)``: their sweep's slopes.

    The lab's sweep (steady procedures) against the closed forms' curves fitted alike, and
    the emulator's full model at 70 C against the sweep's procedure there.
    """
    from gyro_sim.lab.options import QUICK
    from gyro_sim.lab.temperature_sweep import temperature_sweep
    from gyro_sim.model import electronics, imperfections

    tc = 1e-4
    config = rebalanced_config(feedback_tc=tc)
    sweep = temperature_sweep(config, QUICK)
    t = config.temperature
    dt = sweep.temperature - t.reference_c
    w_t = np.sqrt(1 + t.stiffness_tc * dt)  # relative; the drive tracks it
    scale = w_t / (1 + tc * dt)
    raw = np.array(imperfections.closed_forms(config)['zero-rate bias, raw (rad/s)'])
    bias = raw * (w_t * w_t / (1 + t.q_tc * dt) / (1 + tc * dt) - 1)[:, None]
    np.testing.assert_allclose(sweep.scale_factor_tc, np.polyfit(sweep.temperature, scale, 1)[0],
                               rtol=1e-3)
    np.testing.assert_allclose(sweep.bias_tc, np.polyfit(sweep.temperature, bias, 1)[0],
                               rtol=5e-3)
    # and at T0, the closed forms the datasheet prints beside them
    np.testing.assert_allclose(sweep.closed_form.scale_factor, t.stiffness_tc / 2 - tc)
    np.testing.assert_allclose(sweep.closed_form.bias, raw * (t.stiffness_tc - t.q_tc - tc))

    hot = config.at_temperature(70.0)
    rate = (0.3, -0.2, 0.0)
    times = np.arange(0.0, 0.3, 1 / 5000.0)
    w, f = np.tile(rate, (times.size, 1)), np.tile((0.0, 0.0, G), (times.size, 1))
    read = Emulator(hot, 'full').run(times, w, f).rate[times > 0.25].mean(axis=0)
    steady = loops.steady_reading(hot, electronics.calibrate(config), rate)
    np.testing.assert_allclose(read, steady.rates, rtol=1e-7)


@pytest.mark.parametrize('value, message', [
    ('hot', r'electronics\.sense\.feedback_tc: expected a number'),
    (0.01, r'electronics\.sense\.feedback_tc: 0\.01 1/K would scale the feedback torque by')])
def test_feedback_tc_validated(value, message):
    with pytest.raises(params.ConfigError, match=message):
        rebalanced_config(feedback_tc=value)


def test_the_lot_reads_the_command_too():
    """The lot's rate and temperature figures of a rebalanced part: the loop's, not the open's."""
    from gyro_sim.lot import figures
    from gyro_sim.model import imperfections

    config = rebalanced_config()
    rate = figures._rate(config)
    raw = imperfections.closed_forms(config)['zero-rate bias, raw (rad/s)']
    assert rate['bias_raw_1'] == pytest.approx(raw[0], rel=2e-3)
    assert rate['bias_raw_2'] == pytest.approx(raw[1], rel=2e-3)
    assert abs(rate['cross_axis_12']) < 1e-5 and abs(rate['cross_axis_21']) < 1e-5
    assert rate['scale_factor_1'] == pytest.approx(1.0, abs=1e-8)
    t = config.temperature
    temps = figures._temperature(config)
    assert temps['scale_factor_tc_1'] == pytest.approx(t.stiffness_tc / 2, rel=1e-3)


def test_the_loop_shapes_the_pickoff_noise_alike_on_slow_and_full():
    """
    The pickoff noise reaches the rates through the loop's window on both models.

    The fabricated part's readout filter, pickoff noise alone: the rate noise's ASD in band
    and above the loop's bandwidth, slow against full within 15 % (the slow chain's own,
    unshaped pickoff was 25 % above the full model at 200-500 Hz).
    """
    from scipy.signal import welch

    data = yaml.safe_load((resources.config_dir() / 'fabricated.yaml').read_text())
    data['readout'].pop('resolution')
    data['noise'] = {'pickoff': 4e-9, 'seed': 3}
    data['electronics'] = {'sense': {'mode': 'force_rebalance', 'bandwidth_hz': BANDWIDTH_HZ}}
    config = params.config_from_dict(data)
    fs = 5000.0
    t = np.arange(0.0, 4.0, 1 / fs)
    w, f = np.zeros((t.size, 3)), np.tile((0.0, 0.0, G), (t.size, 1))
    bands = ((3.0, 50.0), (50.0, 150.0), (200.0, 500.0))
    asd = {}
    for model in ('slow', 'full'):
        rate = Emulator(config, model).run(t, w, f).rate[t > 0.3]
        freqs, psd = welch(rate, fs, nperseg=1024, axis=0)
        asd[model] = np.array([np.sqrt(psd[(freqs > a) & (freqs < b)].mean(axis=0))
                               for a, b in bands])
    np.testing.assert_allclose(asd['slow'], asd['full'], rtol=0.15)
