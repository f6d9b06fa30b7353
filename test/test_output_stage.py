"""
The part's output stage (``output:``, ``gyro_sim.model.output``): offline and over DDS.

Offline: the validation, the semantics of each step of the chain (the instants, the
decimation, the high-pass, range and LSB after the decimation, stamps, drops), the node's
three entry points bit for bit, the replay of a recording. Over DDS, the real gyro_node fed
1 kHz inputs: the rate of its samples on its own clock, their Allan deviation, and the jitter
and drops of the bus, recorded and replayed bit for bit.
"""

import math

import allantools
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.serialization import serialize_message
from scipy import signal, stats
from sensor_msgs.msg import Temperature
import test_node
import yaml

from gyro_sim import cli
from gyro_sim.errors import ConfigError
from gyro_sim.model import output
from gyro_sim.model.params import config_from_dict
from gyro_sim.resources import load_config
from gyro_sim.ros import conversions, processor, recording, rules

BASE_NS = 1_700_000_000 * 10**9
PERIOD_NS = 1_000_000  # 1 kHz inputs
GRAVITY = np.array([0.0, 0.0, rules.STANDARD_GRAVITY])
N_WHITE = 2.0e-3  # rad/sqrt(s): the noisy part's IEEE N


def _part(noise: dict | None = None, readout: dict | None = None, **stage):
    """Return the default device with ``noise``, ``readout`` and output-stage keys."""
    data = load_config('default').to_dict()
    data['noise'].update(noise or {})
    data['readout'].update(readout or {})
    data['output'] = stage
    return config_from_dict(data)


def _run(config, t_ns, w, f=None, **params):
    """``process_samples`` of Imu inputs (CDR outputs); returns the Published."""
    node = processor.Processor(config, {**recording.default_parameters(config), **params},
                               cdr=True)
    f = np.tile(GRAVITY, (len(t_ns), 1)) if f is None else f
    return node.process_samples(np.asarray(t_ns, dtype=np.int64), w, f, 'base_link')


def _stamps(n: int) -> np.ndarray:
    return BASE_NS + np.arange(n, dtype=np.int64) * PERIOD_NS


# validation ----------------------------------------------------------------------------

@pytest.mark.parametrize('stage, key', [
    ({'data_rate_hz': -200.0}, 'data_rate_hz'),
    ({'data_rate_hz': 1.0e6}, 'data_rate_hz'),  # beyond half the demodulator's rate
    ({'data_rate_hz': 200.0, 'clock_ppm': 2.0e4}, 'clock_ppm'),
    ({'data_rate_hz': 200.0, 'decimation': 'median'}, 'decimation'),
    ({'data_rate_hz': 200.0, 'high_pass_hz': 100.0}, 'high_pass_hz'),  # at data_rate / 2
    ({'data_rate_hz': 200.0, 'latency_s': -1e-3}, 'latency_s'),
    ({'data_rate_hz': 200.0, 'stamp_jitter_s': 5.0}, 'stamp_jitter_s'),
    ({'data_rate_hz': 200.0, 'drop_probability': 1.0}, 'drop_probability'),
    ({'data_rate_hz': 200.0, 'drop_probability': -0.1}, 'drop_probability'),
    ({'latency_s': 1e-3}, 'latency_s'),  # the stage's keys need its clock
    ({'data_rate_hz': 200.0, 'rate': 3}, 'rate'),
])
def test_a_bad_output_section_is_one_error_naming_the_key(stage, key):
    with pytest.raises(ConfigError) as error:
        _part(**stage)
    assert str(error.value).startswith(f'output.{key}:'), error.value


def test_the_data_rate_must_be_below_half_the_demodulators_rate():
    drive_hz = load_config('default').w_d / (2 * math.pi)
    assert _part(data_rate_hz=0.49 * drive_hz).output.data_rate_hz == 0.49 * drive_hz
    with pytest.raises(ConfigError, match="half the demodulator's rate"):
        _part(data_rate_hz=0.5 * drive_hz)


def test_node_parameters_mirror_the_section_and_their_errors_name_the_parameter():
    config = _part(data_rate_hz=200.0, clock_ppm=30.0)
    params = recording.default_parameters(config)
    assert params['output_data_rate_hz'] == 200.0 and params['output_clock_ppm'] == 30.0
    assert params['output_high_pass_hz'] == 0.0  # null
    assert rules.with_output(config, params) == config
    with pytest.raises(ConfigError, match=r'^parameter output_high_pass_hz: output\.'):
        rules.with_output(config, {**params, 'output_high_pass_hz': 150.0})
    with pytest.raises(ConfigError, match='^parameter output_rate:'):
        processor.Processor(config, {**params, 'output_rate': 100.0})
    staged = rules.with_output(load_config('default'), {'output_data_rate_hz': 100.0})
    assert staged.output.data_rate_hz == 100.0


def test_without_the_section_the_config_and_the_node_are_todays():
    config = load_config('default')
    assert 'output' not in config.to_dict()  # a recording's config, the setup caches' keys
    node = processor.Processor(config, recording.default_parameters(config))
    assert node.stage is None


# semantics -----------------------------------------------------------------------------

@pytest.mark.parametrize('ppm', [0.0, 5000.0])
def test_samples_are_on_the_parts_clock_at_data_rate_times_one_plus_ppm(ppm):
    n = 2001  # 2 s of stamps at 1 kHz
    published = _run(_part(data_rate_hz=200.0, clock_ppm=ppm), _stamps(n), np.zeros((n, 3)))
    clock_hz = 200.0 * (1 + ppm * 1e-6)
    count = math.floor(2.0 * clock_hz + 1e-9)
    assert len(published.t_ns) == count  # 400 or 402
    k = np.arange(count)
    np.testing.assert_array_equal(published.t_ns - BASE_NS,
                                  np.round((k + 1) * 1e9 / clock_hz).astype(np.int64))
    # each at the first input at or after its instant
    np.testing.assert_array_equal(published.index,
                                  np.ceil((published.t_ns - BASE_NS) / PERIOD_NS - 1e-12))


@pytest.mark.parametrize('decimation', ['average', 'sample'])
def test_the_model_runs_to_each_instant_and_the_decimation_is_its_rule(decimation):
    # a ramp about E1 at 300 Hz from 1 kHz inputs: the instants fall inside the intervals
    n, slope = 1001, 20.0  # rad/s^2
    t_ns = _stamps(n)
    w = np.zeros((n, 3))
    w[:, 0] = slope * (t_ns - BASE_NS) * 1e-9
    published = _run(_part(data_rate_hz=300.0, decimation=decimation), t_ns, w)
    t_k = published.readings.t
    np.testing.assert_array_equal(t_k, (published.t_ns - BASE_NS) * 1e-9)
    if decimation == 'sample':  # the input interpolated to the instant
        expected = slope * t_k
    else:  # the right rectangle rule: each row weighted by the interval it ends
        rows = np.union1d((t_ns - BASE_NS), published.t_ns - BASE_NS) * 1e-9
        weights = np.diff(rows, prepend=0.0)
        ends = np.searchsorted(rows, t_k)
        starts = np.r_[0, ends[:-1] + 1]
        expected = np.array([np.dot(weights[a:b + 1], slope * rows[a:b + 1])
                             / weights[a:b + 1].sum() for a, b in zip(starts, ends)])
    np.testing.assert_allclose(published.readings.true_rate[:, 0], expected, rtol=1e-12)
    # the rate the part reads follows (its own dynamics lag it a little)
    np.testing.assert_allclose(published.readings.rate[50:, 0], expected[50:], rtol=0.02)


def test_the_high_pass_acts_on_the_decimated_samples():
    n = 3001
    w = np.tile([1.0, -0.5, 0.0], (n, 1))
    noise = {'rate_white': N_WHITE, 'seed': 5}
    plain = _run(_part(noise, data_rate_hz=200.0), _stamps(n), w).readings
    high = _run(_part(noise, data_rate_hz=200.0, high_pass_hz=2.0), _stamps(n), w).readings
    b, a = signal.butter(1, 2.0, btype='highpass', fs=200.0)
    np.testing.assert_allclose(high.rate, signal.lfilter(b, a, plain.rate, axis=0),
                               rtol=1e-12, atol=1e-15)
    assert abs(plain.rate[-100:, 0].mean() - 1.0) < 0.01  # 0.003 rms of the mean of 100
    assert abs(high.rate[-100:, 0].mean()) < 0.01  # the DC is gone, 3 s = 38 time constants
    np.testing.assert_array_equal(high.true_rate, plain.true_rate)


def test_range_and_lsb_come_after_the_decimation():
    n, lsb = 2001, 1.0e-3
    w = np.zeros((n, 3))
    w[:, 0] = 0.1 + 2.5 * (np.arange(n) > 1000)  # 2.6 rad/s beyond the 1 rad/s range
    noise = {'rate_white': N_WHITE, 'seed': 2}
    exact = _run(_part(noise, data_rate_hz=200.0), _stamps(n), w, rate_range=1.0)
    quantized = _run(_part(noise, {'resolution': lsb}, data_rate_hz=200.0), _stamps(n), w,
                     rate_range=1.0)
    rate = quantized.readings.rate
    codes = rate / lsb
    np.testing.assert_allclose(codes, np.round(codes), atol=1e-9)  # whole LSBs after the mean
    over = np.abs(exact.readings.rate).max(axis=1) >= 1.0
    assert 150 < over.sum() < 210  # the second second, but the rotor's rise
    assert np.all(exact.readings.faults[over] == 2)  # over range
    assert np.all(exact.readings.faults[~over] == 0)
    np.testing.assert_array_equal(np.abs(exact.readings.rate[over, 0]), 1.0)
    # the carried remainder: the output's integral within half an LSB of the exact one
    drift = np.cumsum(rate[~over] - exact.readings.rate[~over], axis=0)
    assert np.abs(drift).max() <= lsb / 2 * (1 + 1e-6)
    # the readings themselves are neither clipped nor rounded with the stage
    config = _part(noise, {'resolution': lsb}, data_rate_hz=200.0)
    node = processor.Processor(config, {**recording.default_parameters(config),
                                        'rate_range': 1.0})
    for stamp in _stamps(101).tolist():  # the last at an instant
        step = node.process_fields('imu', (stamp, np.array([2.6, 0, 0]), GRAVITY, 'b'), 0)
    assert step.reading.rate[0] > 2.0 and step.reading.rate[0] / lsb % 1 != 0
    assert step.reading.faults == () and step.samples[0].reading.faults == ('over range',)


def test_the_average_has_the_allan_deviation_of_the_configured_white_noise():
    # 20 s at 1 kHz into 200 Hz samples: sigma(tau) = N / sqrt(tau) within the 99 % interval
    n = 20001
    config = _part({'rate_white': N_WHITE, 'seed': 11}, data_rate_hz=200.0)
    rates = _run(config, _stamps(n), np.zeros((n, 3))).readings.rate
    sampled = _run(_part({'rate_white': N_WHITE, 'seed': 11}, data_rate_hz=200.0,
                         decimation='sample'), _stamps(n), np.zeros((n, 3))).readings.rate
    m = np.array([1, 2, 4, 8, 16])
    for axis in range(2):
        tau, adev, _, _ = allantools.oadev(rates[:, axis], rate=200.0, data_type='freq',
                                           taus=m / 200.0)
        for mi, t, dev in zip(m, tau, adev):
            edf = allantools.edf_greenhall(0, 2, int(mi), len(rates), overlapping=True)
            low, high = allantools.confidence_interval(dev, edf, ci=0.99)
            assert low <= N_WHITE / math.sqrt(t) <= high, (axis, t, dev)
        # the reading at the instant instead: its last interval's white noise, not N at 200 Hz
        _, short, _, _ = allantools.oadev(sampled[:, axis], rate=200.0, data_type='freq',
                                          taus=[1 / 200.0])
        assert short[0] > 1.5 * N_WHITE / math.sqrt(1 / 200.0)


def test_latency_jitter_and_drops_are_seeded_per_sample():
    n = 4001
    config = _part({'seed': 4}, data_rate_hz=200.0, latency_s=2.5e-3, stamp_jitter_s=1e-4,
                   drop_probability=0.25)
    published = _run(config, _stamps(n), np.zeros((n, 3)))
    period_ns = 5_000_000
    k = np.round((published.t_ns - BASE_NS - 2_500_000) / period_ns).astype(int) - 1
    instant = (k + 1) * period_ns
    jitter = (published.t_ns - BASE_NS - 2_500_000 - instant) * 1e-9
    made = math.floor((4.0 - 2.5e-3) * 200)  # instants available by the last input
    assert np.all(np.diff(k) > 0) and k[-1] <= made - 1
    kept = len(k)
    assert stats.binom.ppf(0.0005, made, 0.75) <= kept <= stats.binom.ppf(0.9995, made, 0.75)
    chi2 = np.sum(jitter**2) / 1e-4**2
    assert stats.chi2.ppf(0.0005, kept) <= chi2 <= stats.chi2.ppf(0.9995, kept)
    # published at the first input at or after instant + latency
    np.testing.assert_array_equal(published.index, np.ceil((instant + 2_500_000) / PERIOD_NS))
    # the same seed: the same bus; another seed: another
    again = _run(config, _stamps(n), np.zeros((n, 3)))
    np.testing.assert_array_equal(again.t_ns, published.t_ns)
    other = _run(config, _stamps(n), np.zeros((n, 3)), noise_seed=5)
    assert len(other.t_ns) != kept or np.any(other.t_ns != published.t_ns)


def test_a_restart_runs_the_bus_with_the_restarts_seed():
    # a noiseless part whose bus jitters and drops: a looped record restarts at each pass
    config = _part(data_rate_hz=200.0, stamp_jitter_s=1e-4, drop_probability=0.2)
    one = _stamps(1001)
    looped = np.concatenate([one, one])  # time goes back 1 s: a restart
    published = _run(config, looped, np.zeros((2002, 3)))
    first = published.t_ns[published.index < 1001]
    second = published.t_ns[published.index >= 1001]
    assert len(first) > 100 and len(second) > 100
    assert len(first) != len(second) or np.any(first != second)  # not the first pass again
    again = _run(config, one, np.zeros((1001, 3)))
    np.testing.assert_array_equal(again.t_ns, first)  # the first pass is the run's own


def test_integrate_and_dump_is_the_same_however_the_rows_are_split():
    rng = np.random.default_rng(1)
    values, weights = rng.normal(size=(50, 3)), rng.uniform(0.1, 1.0, 50)
    closes = np.zeros(50, dtype=bool)
    closes[[4, 9, 23, 24, 49]] = True
    whole = np.empty((5, 3))
    output.integrate_and_dump(values, weights, closes, np.zeros(4), whole)
    acc, parts = np.zeros(4), []
    for a, b in ((0, 7), (7, 24), (24, 50)):
        out = np.empty((int(closes[a:b].sum()), 3))
        output.integrate_and_dump(values[a:b], weights[a:b], closes[a:b], acc, out)
        parts.append(out)
    assert np.concatenate(parts).tobytes() == whole.tobytes()
    np.testing.assert_allclose(whole[0], weights[:5] @ values[:5] / weights[:5].sum())


# one path ------------------------------------------------------------------------------

def _staged_config():
    return _part({'rate_white': N_WHITE, 'bias_instability': 1e-3, 'seed': 9},
                 {'resolution': 2e-4, 'bandwidth_hz': 80.0}, data_rate_hz=300.0,
                 clock_ppm=-120.0, high_pass_hz=0.5, latency_s=3e-3, stamp_jitter_s=2e-4,
                 drop_probability=0.1)


def _irregular_inputs(n: int = 1500):
    """Imu inputs 0.5 to 1.5 ms apart, a rate beyond the range, a jump back (a restart)."""
    rng = np.random.default_rng(3)
    t_ns = BASE_NS + np.cumsum(rng.integers(500_000, 1_500_000, n))
    t_ns[900:] -= processor.JUMP_BACK_TOLERANCE_NS + 200 * PERIOD_NS  # restarts there
    w = np.zeros((n, 3))
    w[:, 0] = 2.0 * np.sin(np.arange(n) * 0.01)
    w[:, 1] = 0.3
    return t_ns, w, np.tile(GRAVITY, (n, 1))


def _messages(t_ns, w, f) -> list[tuple[str, tuple, int]]:
    out = []
    for k, stamp in enumerate(t_ns.tolist()):
        if k == 400:  # the substrate warms by 10 K
            heat = Temperature(temperature=35.0)
            out.append(('temperature', conversions.decode_input(
                'temperature', serialize_message(heat)), stamp))
        out.append(('imu', (stamp, w[k], f[k], 'base_link'), stamp))
    return out


def test_node_stepwise_equals_batch_equals_process_samples_bit_for_bit():
    config = _staged_config()
    params = {**recording.default_parameters(config), 'rate_range': 1.5}
    t_ns, w, f = _irregular_inputs()
    inputs = _messages(t_ns, w, f)
    one = processor.Processor(config, params, cdr=True)
    stepwise = [one.process_fields(*message) for message in inputs]
    many = processor.Processor(config, params, cdr=True).process_many(inputs)
    published = [pair for step in stepwise for pair in step.published]
    assert [pair for step in many for pair in step.published] == published
    assert one.time_jumps == 1 and len(published) > 300
    faults = [sample.reading.faults for step in stepwise for sample in step.samples]
    assert ('over range',) in faults and () in faults
    for a, b in zip(stepwise, many):
        assert (a.t_ns, a.gap_s, a.jump_s, a.outputs) == (b.t_ns, b.gap_s, b.jump_s, b.outputs)
        assert a.reading is None or a.reading.rate.tobytes() == b.reading.rate.tobytes()
    # process_samples: the same inputs as arrays (no temperature: it runs at 25 deg C)
    imu = [m for m in inputs if m[0] == 'imu']
    arrays = processor.Processor(config, params, cdr=True).process_samples(t_ns, w, f,
                                                                            'base_link')
    steps = processor.Processor(config, params, cdr=True).process_many(imu)
    expected = [(k, pair) for k, step in enumerate(steps) for pair in step.published]
    assert list(zip(arrays.index.tolist(), zip(arrays.t_ns.tolist(), arrays.outputs))) \
        == expected


def test_the_warm_up_loads_the_stage_on_spares_and_leaves_the_run_alone():
    config = _staged_config()
    params = recording.default_parameters(config)
    warm = processor.Processor(config, params, cdr=True)
    warm.warm_up(batch=True)  # the node's start: the stage's kernels too
    cold = processor.Processor(config, params, cdr=True)
    t_ns, w, f = _irregular_inputs(300)
    a = warm.process_samples(t_ns, w, f, 'base_link')
    b = cold.process_samples(t_ns, w, f, 'base_link')
    assert len(a.t_ns) > 50
    assert (a.t_ns.tolist(), a.outputs) == (b.t_ns.tolist(), b.outputs)


def test_a_recording_with_the_stage_replays_bit_for_bit(tmp_path, capsys):
    config = _staged_config()
    params = recording.default_parameters(config)
    t_ns, w, f = _irregular_inputs(1200)
    bag = tmp_path / 'staged.mcap'
    node = processor.Processor(config, params, cdr=True)
    with recording.open_recording(bag, config, params, np.zeros(6), 'test') as writer:
        readings = recording.feed_samples(node, t_ns, w, f, writer=writer)
    assert cli.main(['replay', str(bag), '--check', '--exact']) == 0
    out = capsys.readouterr().out
    assert 'check: passed' in out
    row = next(line for line in out.splitlines() if line.startswith('/gyro/imu '))
    assert row.split()[1:4] == [str(len(readings.t))] * 3  # recorded, replayed, identical
    assert len(readings.t) < 0.5 * len(t_ns)  # the samples, not the inputs


# the node over DDS ---------------------------------------------------------------------

def _noisy_config_file(tmp_path, **stage) -> str:
    data = load_config('default').with_noise(rate_white=N_WHITE, seed=21).to_dict()
    data['output'] = stage
    path = tmp_path / 'staged.yaml'
    path.write_text(yaml.safe_dump(data))
    return str(path)


def _node_samples(h, seconds: float, pace_s: float) -> tuple[list, np.ndarray]:
    inputs = [(BASE_NS + k * PERIOD_NS, np.zeros(3), GRAVITY)
              for k in range(int(seconds * 1000) + 1)]
    h.wait_matched('imu')
    h.publish('imu', [test_node.imu_msg(ns, w, f) for ns, w, f in inputs], pace_s)
    h.spin_until(lambda: False, 1.0)  # the last samples (best effort: some inputs may be lost)
    stamps, rates = test_node.outputs(h)
    return inputs, stamps, rates


def _set_double(h, name: str, value: float):
    """Ask the running gyro_node to set a double parameter; return its SetParametersResult."""
    client = h.node.create_client(SetParameters, '/gyro_node/set_parameters')
    try:
        assert client.wait_for_service(timeout_sec=test_node.MATCH_TIMEOUT_S)
        future = client.call_async(SetParameters.Request(parameters=[ParameterMsg(
            name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                            double_value=value))]))
        assert h.spin_until(future.done, test_node.OUTPUT_TIMEOUT_S)
        return future.result().results[0]
    finally:
        h.node.destroy_client(client)


def test_the_node_publishes_200_samples_per_second_of_stamps_with_the_white_noise(
        harness, ros_env, tmp_path):
    ppm = 5000.0
    config = _noisy_config_file(tmp_path, data_rate_hz=200.0, clock_ppm=ppm)
    with test_node.gyro_node(ros_env, '-p', f'config_file:={config}'):
        inputs, stamps, rates = _node_samples(harness, 5.0, test_node.PACE_S)
        refused = _set_double(harness, 'output_rate', 100.0)  # the stage has the clock
        assert not refused.successful and 'output_data_rate_hz' in refused.reason
        assert _set_double(harness, 'rate_stddev', 0.01).successful
    clock_hz = 200.0 * (1 + ppm * 1e-6)
    k = np.arange(len(stamps))
    grid = np.round((k + 1) * 1e9 / clock_hz).astype(np.int64)
    origin = stamps[0] - grid[0]
    assert origin in {ns for ns, _, _ in inputs[:5]}  # the first input the node accepted
    np.testing.assert_array_equal(stamps - origin, grid)  # every sample, on the part's clock
    span = (inputs[-1][0] - origin) * 1e-9
    made = math.floor(span * clock_hz + 1e-9)  # the instants up to the last input
    assert made - 1 <= len(stamps) <= made  # the last input may be lost (best effort)
    assert len(stamps) > 5.0 * 200.0 * 1.004  # 1005 samples in 5 s, not 1000
    for axis in range(2):
        tau, adev, _, _ = allantools.oadev(rates[:, axis], rate=200.0, data_type='freq',
                                           taus=[1 / 200.0, 4 / 200.0])
        for mi, t, dev in zip((1, 4), tau, adev):
            edf = allantools.edf_greenhall(0, 2, mi, len(rates), overlapping=True)
            # 1000 samples: +-9 % at 99.9 % (this seed reads 7 % high at 5 ms, offline too)
            low, high = allantools.confidence_interval(dev, edf, ci=0.999)
            assert low <= N_WHITE / math.sqrt(t) <= high, (axis, t, dev)


def test_the_nodes_bus_jitters_and_drops_and_its_recording_replays_exactly(
        harness, ros_env, tmp_path, capsys):
    bag = tmp_path / 'bus.mcap'
    jitter_s, p = 2e-4, 0.2
    with test_node.gyro_node(ros_env, '-p', 'output_data_rate_hz:=200.0',
                             '-p', f'output_stamp_jitter_s:={jitter_s}',
                             '-p', f'output_drop_probability:={p}',
                             '-p', 'output_latency_s:=0.001', '-p', f'record:={bag}') as lines:
        inputs, stamps, _ = _node_samples(harness, 3.0, test_node.RECORD_PACE_S)
    assert lines.wait_for(f'messages to {bag}', test_node.EXIT_TIMEOUT_S), lines.lines[-5:]
    period_ns, latency_ns = 5_000_000, 1_000_000
    best = None
    for origin in [ns for ns, _, _ in inputs[:5]]:  # the first input the node accepted
        k = np.round((stamps - origin - latency_ns) / period_ns).astype(int) - 1
        residual = (stamps - origin - latency_ns - (k + 1) * period_ns) * 1e-9
        if best is None or np.sum(residual**2) < np.sum(best[1]**2):
            best = (k, residual, origin)
    k, residual, origin = best
    assert np.all(np.diff(k) > 0)
    made = int(k[-1]) + 1  # the samples made up to the last one published
    kept = len(k)
    assert stats.binom.ppf(0.0005, made, 1 - p) <= kept <= stats.binom.ppf(0.9995, made, 1 - p)
    chi2 = np.sum(residual**2) / jitter_s**2
    assert stats.chi2.ppf(0.0005, kept) <= chi2 <= stats.chi2.ppf(0.9995, kept)
    assert cli.main(['replay', str(bag), '--check', '--exact']) == 0
    out = capsys.readouterr().out
    assert 'check: passed' in out
    row = next(line for line in out.splitlines() if line.startswith('/gyro/imu '))
    assert int(row.split()[1]) >= kept  # recorded: the subscriber may have missed none
