"""The live emulator: sample-by-sample updates reproduce the offline run; faults saturate."""

import copy

import numpy as np
import pytest

from gyro_sim.model import coeffs, electronics, emulator, simulate
from gyro_sim.model.inputs import Inputs, Table
from gyro_sim.model.params import STANDARD_GRAVITY
from gyro_sim.resources import load_config


@pytest.fixture(scope='module')
def config():
    return load_config('default')


def _history(duration=0.15, fs=1000.0):
    t = np.arange(int(duration * fs) + 1) / fs
    w = np.zeros((len(t), 3))
    w[:, 0] = np.where(t >= 0.02, 5.0, 0.0)
    w[:, 1] = np.where(t > 0.08, 3.0, 0.0)
    w[:, 2] = np.where(t > 0.08, 20.0, 0.0)
    f = np.tile([0.0, 0.0, STANDARD_GRAVITY], (len(t), 1))
    return t, w, f, fs


def _offline_rates(config, t, w, f, fs, model):
    run = simulate.run(config, Inputs(Table(t, w), Table(t, f)), t[-1], fs, model)
    return electronics.calibrate(config).read(run.z1, run.z2)[0], run


def test_slow_updates_equal_the_offline_run_to_round_off(config):
    t, w, f, fs = _history()
    offline, run = _offline_rates(config, t, w, f, fs, 'slow')
    emu = emulator.Emulator(config, 'slow')
    readings = [emu.update(t[k], w[k], f[k]) for k in range(len(t))]
    live = np.array([r.rate for r in readings])
    assert np.abs(live - offline).max() < 1e-9 * np.abs(offline).max()
    tilts = np.array([r.tilt[:2] for r in readings])
    # the quasi-static tilt takes the input slope of the interval just integrated (causal),
    # the offline run that of the interval starting there: they differ where the slope changes
    slopes = np.diff(w, axis=0)
    steady = np.ones(len(t), dtype=bool)
    steady[1:-1] = np.all(slopes[1:] == slopes[:-1], axis=1)
    diff = np.abs(tilts - run.state[:, [0, 2]])
    assert diff[steady].max() < 1e-9 * np.abs(run.state[:, 2]).max()
    assert diff.max() < 2 * np.abs(slopes).max() * fs / config.w_t**2
    assert readings[-1].rate_error == pytest.approx(live[-1] - w[-1, :2])


def test_full_updates_settle_on_the_offline_reading(config):
    t, w, f, fs = _history(0.1)
    offline, _ = _offline_rates(config, t, w, f, fs, 'full')
    emu = emulator.Emulator(config, 'full')
    live = np.array([emu.update(t[k], w[k], f[k]).rate for k in range(len(t))])
    assert live[-1] == pytest.approx(offline[-1], rel=1e-6)


def test_time_must_increase(config):
    emu = emulator.Emulator(config)
    emu.update(1.0, np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match='does not follow'):
        emu.update(1.0, np.zeros(3), np.zeros(3))


def test_faults_saturate_the_outputs(config):
    contact = config.device.gap / config.device.radius
    emu = emulator.Emulator(config, rate_range=2.0,
                            initial=np.array([2 * contact, 0, 0, 0, 0, 0]))
    r = emu.update(0.0, np.array([5.0, 0, 0]), np.zeros(3))
    assert 'contact' in r.faults
    assert np.hypot(r.tilt[0], r.tilt[1]) <= contact * (1 + 1e-12)
    emu = emulator.Emulator(config, rate_range=2.0)
    t, w, f, _ = _history(0.15)
    readings = [emu.update(t[k], w[k], f[k]) for k in range(len(t))]
    assert 'over range' in readings[-1].faults
    assert np.abs(readings[-1].rate).max() == pytest.approx(2.0)
    assert readings[0].faults == ()


def test_full_demodulation_does_not_depend_on_how_the_inputs_are_split():
    # A 10 kHz drive with 1 kHz inputs puts a grid point of the demodulator (32 a period)
    # on each input time, within round-off on either side: each such point must be taken
    # there, not skipped or left unset. Splitting every interval in two changes nothing.
    config = load_config('default').with_drive(frequency_hz=10000.0)
    w, f = np.array([5.0, 2.0, 0.0]), np.array([0.0, 0.0, STANDARD_GRAVITY])
    whole, halves = emulator.Emulator(config, 'full'), emulator.Emulator(config, 'full')
    whole.update(0.0, w, f)
    halves.update(0.0, w, f)
    for k in range(1, 81):
        a = whole.update(k * 1e-3, w, f)
        halves.update((k - 0.5) * 1e-3, w, f)
        b = halves.update(k * 1e-3, w, f)
        if k > 1:
            assert np.allclose(a.rate, b.rate, rtol=1e-9, atol=1e-12), k
            assert np.allclose(a.quadrature, b.quadrature, rtol=1e-9, atol=1e-12), k


def test_the_packed_groups_unpack_to_the_same_coeffs():
    # the noisy kernel takes the Coeffs as an array: every field, in order, must come back
    c = load_config('fabricated').coeffs
    assert coeffs.unpack(np.array(c, dtype=float)) == c
    count = np.arange(coeffs.SIZE, dtype=float) + 1.0  # no field left at its default
    assert coeffs.unpack(count) == coeffs.Coeffs(*count)


@pytest.mark.parametrize('name', ['default', 'fabricated'])
def test_run_in_pieces_equals_update_one_by_one_bit_for_bit(name):
    # Emulator.run steps the slow model in one compiled call per piece: the same readings,
    # faults and state as update, for the ideal part and the noisy, filtered, quantized one
    config = load_config(name)
    t, w, f, _ = _history(0.12)
    w[:, 2] += np.linspace(0.0, 3.0, len(t))  # every slope different
    f[:, 0] = 0.5 * np.sin(40.0 * t)
    stepped = emulator.Emulator(config, rate_range=5.5)
    one = [stepped.update(*sample) for sample in zip(t, w, f)]
    batched = emulator.Emulator(config, rate_range=5.5)
    pieces = [batched.run(t[a:b], w[a:b], f[a:b]) for a, b in ((0, 1), (1, 40), (40, len(t)))]
    for field in ('rate', 'in_phase', 'quadrature', 'tilt', 'true_rate'):
        assert np.array_equal(np.vstack([getattr(p, field) for p in pieces]),
                              np.array([getattr(r, field) for r in one])), field
    assert [emulator.FAULTS[c] for p in pieces for c in p.faults] == [r.faults for r in one]
    assert any(r.faults for r in one) and not all(r.faults for r in one)
    # and the state after: the next input reads the same either way
    after = (t[-1] + 1e-3, w[-1], f[-1])
    assert np.array_equal(stepped.update(*after).rate, batched.update(*after).rate)
    with pytest.raises(ValueError, match='does not follow'):
        batched.run(t[-3:], w[-3:], f[-3:])
    fresh = emulator.Emulator(config)
    empty = fresh.run(t[:0], w[:0], f[:0])  # nothing in, nothing out, no time origin set
    assert empty.rate.shape == (0, 2) and not fresh.started


@pytest.mark.parametrize('model', ['slow', 'full'])
def test_a_copy_runs_on_exactly_as_the_original(model):
    # the node warms its kernels up on a deep copy: the copy's buffers must be whole, not
    # copies of views that the kernels no longer read
    config = load_config('fabricated')
    original = emulator.Emulator(config, model)
    for k in range(3):
        original.update(k * 1e-3, [0.5, 0.0, 0.0], [0.0, 0.0, STANDARD_GRAVITY])
    copy_ = copy.deepcopy(original)
    inputs = (np.arange(3, 8) * 1e-3, np.tile([0.5, -0.2, 0.0], (5, 1)),
              np.tile([0.0, 0.0, STANDARD_GRAVITY], (5, 1)))
    updated = np.array([copy_.update(*sample).rate for sample in zip(*inputs)])
    ran = original.run(*inputs).rate
    assert np.all(np.isfinite(ran[-1]))
    assert np.array_equal(ran, updated)


def test_a_temperature_within_the_quantum_leaves_the_part_as_it_is():
    # the node passes its temperature with every input: below TEMPERATURE_QUANTUM from the
    # part's it changes nothing (the readings of no temperature, bit for bit); at it the
    # part is re-derived there
    config = load_config('fabricated')
    t, w, f, _ = _history(0.05)
    start = config.temperature.initial_c
    near = start + 0.9 * emulator.TEMPERATURE_QUANTUM
    plain, given, moved = (emulator.Emulator(config) for _ in range(3))
    rates = {name: [] for name in ('plain', 'given', 'moved')}
    for k, sample in enumerate(zip(t, w, f)):
        rates['plain'].append(plain.update(*sample).rate)
        rates['given'].append(given.update(*sample, temperature_c=near).rate)
        hot = near if k < 20 else start + emulator.TEMPERATURE_QUANTUM
        rates['moved'].append(moved.update(*sample, temperature_c=hot).rate)
    assert np.array_equal(rates['plain'], rates['given'])
    assert given.temperature_c == start
    assert moved.temperature_c == start + emulator.TEMPERATURE_QUANTUM
    assert np.array_equal(rates['moved'][:21], rates['plain'][:21])
    assert not np.array_equal(rates['moved'][21:], rates['plain'][21:])
