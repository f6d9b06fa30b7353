"""
Records at the part's output rate through its decimation (``gyro_sim.model.output.average``).

The integrate and dump averages each output period's readings and stamps the period's end;
a static record of a part whose readout band reaches past the record's Nyquist frequency
reads its white noise right when recorded that way (point samples at the output rate fold
the band's upper part into it and read high), and a record rate too low for the part's
bandwidth is flagged.
"""

from dataclasses import replace
import math

import numpy as np
import pytest

from gyro_sim.lab import bench, static
from gyro_sim.lab.options import QUICK
from gyro_sim.model import output
from gyro_sim.model.params import config_from_dict
from gyro_sim.resources import load_config
from gyro_sim.ros import processor, recording


def test_average_is_the_mean_of_each_periods_readings_stamped_at_its_end():
    t = np.arange(1, 13) * 0.25            # 4 readings a 1 s period, 3 periods
    values = np.column_stack([t, 2 * t])
    t_out, means = output.average(t, values, 1.0)
    np.testing.assert_allclose(t_out, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(means[:, 0], [0.625, 1.625, 2.625])  # (0.25 + .. + 1) / 4
    np.testing.assert_allclose(means[:, 1], 2 * means[:, 0])


def test_a_reading_at_a_periods_end_closes_that_period():
    # stamps computed as i / rate, which are not exact multiples of the period in binary
    rate = 3000.0
    t = np.arange(1, 3001) / rate
    t_out, means = output.average(t, np.ones(len(t)), 30 / rate)
    assert len(t_out) == 100
    np.testing.assert_allclose(means, 1.0)


def test_average_refuses_what_it_cannot_average():
    with pytest.raises(ValueError, match='period'):
        output.average(np.arange(3.0), np.zeros(3), 0.0)
    with pytest.raises(ValueError, match='increase'):
        output.average(np.array([2.0, 1.0]), np.zeros(2), 1.0)
    t_out, means = output.average(np.empty(0), np.empty((0, 2)), 1.0)
    assert t_out.shape == (0,) and means.shape == (0, 2)


def _white_behind_100_hz(n: float):
    data = load_config('default').to_dict()
    data['noise'].update({'rate_white': n})
    data['readout'].update({'bandwidth_hz': 100.0, 'filter_order': 2})
    return config_from_dict(data)


def test_a_record_has_whole_periods_from_the_first_after_the_settling():
    config = _white_behind_100_hz(1e-4)
    rec = bench.record(config, 2.0, 200.0, 4)
    assert rec.input_rate == 800.0 and len(rec.t) == 400
    np.testing.assert_allclose(np.diff(rec.t), 1 / 200.0)
    assert rec.t[0] >= bench.settle_time(config)


def _staged(lsb: float, **bus):
    data = load_config('default').to_dict()
    data['noise'].update({'rate_white': 1e-3, 'seed': 8})
    data['readout'].update({'resolution': lsb})
    data['output'] = {'data_rate_hz': 200.0, 'clock_ppm': 100.0, **bus}
    return config_from_dict(data)


def test_a_part_with_an_output_stage_is_recorded_through_it_at_its_own_rate():
    lsb = 1e-4
    config = _staged(lsb, stamp_jitter_s=1e-4, drop_probability=0.2)  # the bus: not the lab's
    rec = bench.record(config, 2.0, 50.0, 4)  # the part's rate, not the 50 Hz asked for
    assert rec.output_rate == 200.0 * (1 + 100e-6) and rec.input_rate == 4 * rec.output_rate
    assert len(rec.t) == round(2.0 * rec.output_rate)  # no sample dropped
    np.testing.assert_allclose(np.diff(rec.t), 1 / rec.output_rate, rtol=1e-6)  # ns grid
    codes = rec.rate / lsb
    np.testing.assert_allclose(codes, np.round(codes), atol=1e-9)  # the LSB after the average
    # the node's samples of the same inputs, bit for bit
    config = _staged(lsb)
    n = round((bench.settle_time(config) + 2.0) * rec.output_rate + 1) * 4 + 2
    t_ns = np.round(np.arange(n) * 1e9 / rec.input_rate).astype(np.int64)
    w, f = bench.rest_inputs(n)
    node = processor.Processor(config, recording.default_parameters(config))
    published = node.process_samples(t_ns, w, f, 'base_link').readings
    first = int(np.searchsorted(published.t, rec.t[0]))
    assert published.rate[first:first + len(rec.t)].tobytes() == rec.rate.tobytes()


@pytest.mark.slow
def test_averaged_records_do_not_fold_the_band_above_their_nyquist_frequency():
    """White rate noise behind a 100 Hz filter, recorded at 100 Hz: averaged, not sampled."""
    n = 1e-4
    config = _white_behind_100_hz(n)
    options = replace(QUICK, static_duration=600.0, output_rate=100.0, oversampling=4)
    averaged = static.static(config, options, 100.0)
    sampled = static.static(config, replace(options, oversampling=1), 100.0)
    assert averaged.aliased and sampled.aliased  # 100 Hz is below 2.5 x 100 Hz
    for axis in (0, 1):
        assert averaged.allan[axis].n.value == pytest.approx(n, rel=0.05)
        # point samples at 100 Hz: the filtered band to 50 Hz and its skirt fold in
        assert sampled.allan[axis].n.value > 1.15 * n


def test_the_readings_come_8_bandwidths_apart_and_at_least_two_a_period():
    assert static.readings_per_period(800.0, 257.0) == 3   # 2400 Hz >= 8 x 257 Hz
    assert static.readings_per_period(100.0, 20.0) == 2
    assert static.readings_per_period(100.0, 100.0) == 8


def test_the_record_rate_is_the_lowest_doubling_of_100_hz_past_2_5_bandwidths():
    assert static.record_rate(20.0) == 100.0
    assert static.record_rate(40.0) == 100.0
    assert static.record_rate(41.0) == 200.0
    assert static.record_rate(300.0) == 800.0
    assert math.isclose(static.RATE_PER_BANDWIDTH, 2.5)
    with pytest.raises(ValueError, match='bandwidth'):
        static.record_rate(math.nan)
