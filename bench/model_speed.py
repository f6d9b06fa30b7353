"""
Model rows: slow against full, cost growth, real-time factors, the cost of the noise.

Times are the shortest of a few repetitions (a shared machine only ever slows a run down);
every compiled function is called once before it is timed, so no row includes compilation.
"""

from dataclasses import replace
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import time

import numpy as np
from table import best_time, Row, target_row

from gyro_sim.model import inputs, integrate, simulate, slow, temperature
from gyro_sim.model.emulator import Emulator
from gyro_sim.model.inputs import Inputs
from gyro_sim.model.params import Config, config_from_dict, Noise, ReadoutChain
from gyro_sim.resources import load_config
from gyro_sim.scenario import load_scenario

REPO_ROOT = Path(__file__).resolve().parent.parent
SECTION_VI = REPO_ROOT / 'test' / 'scenarios' / 'constant_rate.yaml'
INPUT_RATE = 1000.0  # Hz, the node's input in the real-time rows
RATE = (1.0, 0.0, 0.0)  # rad/s about E1


def scaled(config: Config, drive_hz: float) -> Config:
    """Return the device with every stiffness scaled so the tuned drive is at ``drive_hz``."""
    data = config.to_dict()
    factor = (2 * math.pi * drive_hz / config.w_t) ** 2
    for key in ('torsion_stiffness', 'torsion_cubic', 'spring_stiffness'):
        data['device'][key] *= factor
    data['drive']['frequency_hz'] = None
    return config_from_dict(data, source=f'{config.source} scaled to {drive_hz:g} Hz')


def _envelope_error(slow_run, full_run) -> float:
    """Largest |Z_slow - Z_full| over both axes, relative to the largest |Z_full|."""
    ok = ~np.isnan(full_run.z1)
    z_s = np.concatenate([slow_run.z1[ok], slow_run.z2[ok]])
    z_f = np.concatenate([full_run.z1[ok], full_run.z2[ok]])
    return float(np.abs(z_s - z_f).max() / np.abs(z_f).max())


def _slow_vs_full(name, config, inputs, duration, sample_rate, repeat):
    runs, times = {}, {}
    for model in ('slow', 'cubic', 'full'):
        def once(model=model):
            runs[model] = simulate.run(config, inputs, duration, sample_rate, model)
        once()  # compiles, builds the slow flow
        times[model] = best_time(once, repeat)
    error = _envelope_error(runs['slow'], runs['full'])
    batch, same = _slow_batch(config, inputs, duration, sample_rate, runs['slow'], repeat)
    section = 'slow vs full'
    return [
        Row(section, f'{name}: full model, wall', f'{times["full"]:.3g} s'),
        Row(section, f'{name}: cubic model, wall', f'{times["cubic"]:.3g} s', '',
            f'{times["full"] / times["cubic"]:.2f}x faster than full'),
        Row(section, f'{name}: slow model, wall', f'{times["slow"]:.3g} s', '',
            f'{times["full"] / times["slow"]:.0f}x faster than full'),
        Row(section, f'{name}: slow model, SlowStepper.run over the same steps',
            f'{batch:.3g} s', '', f'{times["full"] / batch:.0f}x faster than full; '
            f'amplitudes {same}'),
        Row(section, f'{name}: slow envelope error vs full', f'{error:.2e} of max |Z|'),
    ]


def _slow_batch(config, inputs, duration, sample_rate, reference, repeat):
    """Time the slow run's steps in one SlowStepper.run call (inputs without breakpoints)."""
    sc = config.scaling
    t = reference.t
    if len(inputs.breakpoints(0.0, t[-1])) != 2:
        raise ValueError('the batch row needs inputs without breakpoints')
    seg = inputs.segment(0.0, sc)
    segs = np.tile(seg, (len(t) - 1, 1))
    stepper = slow.SlowStepper(config)
    x0 = stepper.initial(np.zeros(6), seg[1:4])
    tau = sc.tau(t)
    states = stepper.run(x0.copy(), tau, segs)
    same = 'bit-identical' if np.array_equal(states[:, 2] + 1j * states[:, 3],
                                             reference.z1[1:]) else 'DIFFER'
    return best_time(lambda: stepper.run(x0.copy(), tau, segs), max(repeat, 3)), same


def slow_vs_full() -> list[Row]:
    """Wall time of 1 s at the default device and of the paper's section VI run, per model."""
    default = load_config('default')
    rows = _slow_vs_full('default device, 1 s at 1 rad/s', default, Inputs.still(RATE), 1.0,
                         2000.0, 1)
    scenario = load_scenario(SECTION_VI)
    kanso = scenario.apply_drive(load_config('kanso2004'))
    rows += _slow_vs_full(f'section VI ({SECTION_VI.name}, {scenario.duration:g} s)', kanso,
                          scenario.inputs, scenario.duration, scenario.sample_rate, 3)
    return rows


def _per_second(config, model, horizon, repeat=1):
    inputs = Inputs.still(RATE)
    # warm up: compiled code loaded, and a slow run's first second here is up to 2x slower
    simulate.run(config, inputs, horizon if model == 'slow' else 0.01, INPUT_RATE, model)
    return best_time(lambda: simulate.run(config, inputs, horizon, INPUT_RATE, model),
                     repeat) / horizon


def cost_growth() -> list[Row]:
    """Cost per simulated second against the horizon and against the drive frequency."""
    default = load_config('default')
    rows = []
    section = 'cost growth'
    # Linear: the marginal cost of a simulated second (the difference quotient of the wall
    # time between horizons, free of the fixed set-up cost) stays the same as they grow.
    for model, horizons in (('full', (0.05, 0.1, 0.2)), ('slow', (1.0, 2.0, 4.0))):
        walls = [_per_second(default, model, h, 1 if model == 'full' else 3) * h
                 for h in horizons]
        marginal = [(w2 - w1) / (h2 - h1) for h1, h2, w1, w2 in
                    zip(horizons, horizons[1:], walls, walls[1:])]
        text = (', '.join(f'{h:g} s: {w:.3g} s' for h, w in zip(horizons, walls))
                + '; marginal ' + ', '.join(f'{m:.3g}' for m in marginal) + ' s per s')
        ratio = marginal[-1] / marginal[0]
        rows.append(Row(section, f'{model}: wall time vs horizon', text,
                        'linear (marginal ratio 1)', f'{ratio:.2f}',
                        'met' if 0.8 < ratio < 1.25 else 'NOT met'))
    drives = (5e3, 10e3, 20e3, 40e3)
    for model, horizon, expect in (('full', 0.05, 'grows ~ drive (ratio ~8)'),
                                   ('slow', 1.0, 'flat (ratio 1)')):
        costs = [_per_second(scaled(default, f), model, horizon, 1 if model == 'full' else 3)
                 for f in drives]
        text = ', '.join(f'{f / 1e3:g} kHz: {c:.3g}' for f, c in zip(drives, costs))
        ratio = costs[-1] / costs[0]
        ok = 5 < ratio < 12 if model == 'full' else 0.8 < ratio < 1.25
        rows.append(Row(section, f'{model}: wall s per simulated s vs drive, {horizon:g} s',
                        text, expect, f'{ratio:.2f} (40 vs 5 kHz)', 'met' if ok else 'NOT met'))
    costs = [_batch_per_second(scaled(default, f)) for f in drives]
    text = ', '.join(f'{f / 1e3:g} kHz: {c:.3g}' for f, c in zip(drives, costs))
    ratio = costs[-1] / costs[0]
    rows.append(Row(section, 'slow: SlowStepper.run, wall s per simulated s vs drive, 1 kHz '
                    'input', text, 'flat (ratio 1)', f'{ratio:.2f} (40 vs 5 kHz)',
                    'met' if 0.8 < ratio < 1.25 else 'NOT met'))
    return rows


def _batch_per_second(config, duration=5.0):
    t, w, f = _input_samples(duration)
    segs = inputs.linear_segments(config.scaling, t, w, f)
    tau = config.scaling.w_t * t
    stepper = slow.SlowStepper(config)
    x0 = stepper.initial(np.zeros(6), segs[0, 1:4])
    stepper.run(x0.copy(), tau, segs)
    return best_time(lambda: stepper.run(x0.copy(), tau, segs), 3) / duration


def _input_samples(duration):
    """Return the real-time rows' input: 1 kHz samples of a constant rate, lying flat."""
    t = np.arange(int(duration * INPUT_RATE) + 1) / INPUT_RATE
    w = np.tile(RATE, (len(t), 1))
    f = np.tile((0.0, 0.0, 9.80665), (len(t), 1))
    return t, w, f


def _emulator_rtf(config, model, duration):
    t, w, f = _input_samples(duration)

    def once():
        emu = Emulator(config, model)
        for sample in zip(t, w, f):
            emu.update(*sample)

    Emulator(config, model).update(0.0, w[0], f[0])  # calibration cached, kernels compiled
    return duration / best_time(once, 2)


def _emulator_run_row(config, duration=2.0):
    """Emulator.run, the batch form of update (one compiled call), over the same samples."""
    t, w, f = _input_samples(duration)
    rtf = duration / best_time(lambda: Emulator(config, 'slow').run(t, w, f), 2)
    return Row('real time, 1 kHz input', 'slow: Emulator.run, all inputs in one call',
               f'{rtf:.3g} x', '', 'one compiled call after the first input')


#: Where an Emulator.update call goes: (label, file suffix, function), cProfile tottime. A
#: numba kernel is no Python function to the profiler: its time is its caller's own.
EMULATOR_PARTS = (('update itself (the input row, the Reading)', 'model/emulator.py', 'update'),
                  ('_feed with the compiled kernel it calls', 'model/emulator.py', '_feed'))


def _emulator_profile_row(config, duration=2.0):
    """Shares of an Emulator.update call by function (cProfile, own time)."""
    import cProfile
    import pstats
    t, w, f = _input_samples(duration)
    emu = Emulator(config, 'slow')
    profiler = cProfile.Profile()
    profiler.enable()
    for sample in zip(t, w, f):
        emu.update(*sample)
    profiler.disable()
    stats = pstats.Stats(profiler).stats
    whole = sum(row[2] for row in stats.values())

    def own(suffix, func):
        return sum(row[2] for (file, _, name), row in stats.items()
                   if name == func and file.endswith(suffix))

    shares = ', '.join(f'{label} {own(suffix, func) / whole:.0%}'
                       for label, suffix, func in EMULATOR_PARTS)
    return Row('real time, 1 kHz input', 'slow: Emulator.update profile (cProfile, own time)',
               shares)


def _stepper_rtf(config, model, duration):
    t, w, f = _input_samples(duration)
    segs = inputs.linear_segments(config.scaling, t, w, f)
    tau = config.scaling.w_t * t
    if model == 'slow':
        stepper = slow.SlowStepper(config)
        x0 = stepper.initial(np.zeros(6), segs[0, 1:4])
    else:
        stepper = integrate.Stepper(model, config.coeffs)
        x0 = np.zeros(6)

    def once():
        x = x0.copy()
        for i, seg in enumerate(segs):
            stepper.step(x, seg, tau[i], tau[i + 1])

    stepper.step(x0.copy(), segs[0], tau[0], tau[1])
    return duration / best_time(once, 2), (stepper, x0, tau, segs)


def real_time() -> list[Row]:
    """Real-time factors at 1 kHz input: per-call stepper, batch stepper, Emulator.update."""
    default = load_config('default')
    section = 'real time, 1 kHz input'
    rows = []
    rtf, (stepper, x0, tau, segs) = _stepper_rtf(default, 'slow', 5.0)
    rows.append(target_row(section, 'slow: SlowStepper.step, one call per input', rtf, 'x',
                           1000))
    stepper.run(x0.copy(), tau, segs)
    batch = 5.0 / best_time(lambda: stepper.run(x0.copy(), tau, segs), 3)
    rows.append(target_row(section, 'slow: SlowStepper.run, all inputs in one call', batch,
                           'x', 1000))
    rows.append(_jittered_row(stepper, x0, tau, segs, batch))
    rows.append(target_row(section, 'slow: Emulator.update (what the node calls)',
                           _emulator_rtf(default, 'slow', 2.0), 'x', 200))
    rows.append(_emulator_run_row(default))
    rows.append(_emulator_profile_row(default))
    ten = scaled(default, 10e3)
    for model in ('cubic', 'full'):
        for config, drive in ((default, f'{default.w_d / 2e3 / math.pi:.1f} kHz'),
                              (ten, '10 kHz')):
            rtf, _ = _stepper_rtf(config, model, 0.1)
            target = 1.0 if config is ten else None
            quantity = f'{model}: Stepper.step, drive {drive}'
            rows.append(target_row(section, quantity, rtf, 'x', target) if target else
                        Row(section, quantity, f'{rtf:.3g} x'))
            rtf = _emulator_rtf(config, model, 0.05)
            quantity = f'{model}: Emulator.update, drive {drive}'
            rows.append(target_row(section, quantity, rtf, 'x', target) if target else
                        Row(section, quantity, f'{rtf:.3g} x'))
    rows.append(_reference_row(default))
    return rows


def _jittered_row(stepper, x0, tau, segs, regular):
    """Return the row of SlowStepper.run on jittered stamps: every exp(L0 h) computed."""
    rng = np.random.default_rng(0)
    jittered = tau + np.concatenate([[0.0], rng.uniform(-1e-3, 1e-3, len(tau) - 1)])
    stepper.run(x0.copy(), jittered, segs)
    rtf = 5.0 / best_time(lambda: stepper.run(x0.copy(), jittered, segs), 3)
    return Row('real time, 1 kHz input', 'slow: SlowStepper.run, jittered stamps (no h repeats)',
               f'{rtf:.3g} x', '', f'exp(L0 h) is {1 - rtf / regular:.0%} of its time')


_REFERENCE_CHILD = """
import json, sys, time
import numpy as np
from gyro_sim.model import integrate
from gyro_sim.resources import load_config
c = load_config('default').coeffs
seg = np.array([0.0, 1e-5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -3.9e-6, 0.0, 0.0, 0.0])
x = np.array([1e-3, 0.0, -5e-4, 2e-4, 1e-4, 0.0])
stepper = integrate.Stepper('full', c)
tau = float(sys.argv[1])
start = time.perf_counter()
stepper.step(x, seg, 0.0, tau)
print(json.dumps({'wall': time.perf_counter() - start, 'x': x.tolist()}))
"""


def _reference_row(config):
    """Return the row of the pure-Python reference (NUMBA_DISABLE_JIT=1) vs the compiled path."""
    duration = 2e-3
    tau = config.w_t * duration
    results = {}
    for jit_off in ('1', '0'):
        env = dict(os.environ, NUMBA_DISABLE_JIT=jit_off)
        out = subprocess.run([sys.executable, '-c', _REFERENCE_CHILD, repr(tau)], env=env,
                             capture_output=True, text=True, check=True, cwd=REPO_ROOT)
        results[jit_off] = json.loads(out.stdout)
    compiled = min(best_time(lambda: _one_full_step(config, tau), 3), results['0']['wall'])
    x_ref, x_jit = np.array(results['1']['x']), np.array(results['0']['x'])
    deviation = float(np.abs(x_ref - x_jit).max() / np.abs(x_ref).max())
    return Row('real time, 1 kHz input',
               f'full: pure-Python reference path (NUMBA_DISABLE_JIT=1), {duration * 1e3:g} ms',
               f'{duration / results["1"]["wall"]:.2g} x', 'agrees with compiled',
               f'compiled {results["1"]["wall"] / compiled:.0f}x faster; '
               f'deviation {deviation:.1e}', 'met' if deviation < 1e-12 else 'NOT met')


def _one_full_step(config, tau):
    seg = np.array([0.0, 1e-5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -3.9e-6, 0.0, 0.0, 0.0])
    integrate.Stepper('full', config.coeffs).step(np.zeros(6), seg, 0.0, tau)


def temperature_move() -> list[Row]:
    """Return the rows of the slow flow moved by 0.01 K (``temperature.flow_at``) and built."""
    config = load_config('fabricated')
    flow = slow.slow_flow(config)
    warmer = config.at_temperature(config.temperature.initial_c + 0.01)
    moved = best_time(lambda: [temperature.flow_at(flow, warmer) for _ in range(100)]) / 100
    built = best_time(lambda: slow.slow_flow.__wrapped__(warmer), repeat=1)
    section = 'temperature'
    return [target_row(section, 'slow flow moved by 0.01 K (flow_at)', moved * 1e3, 'ms', 1.0,
                       higher_is_better=False),
            Row(section, 'slow flow built there (Floquet set-up)', f'{built:.3g} s', '',
                f'{built / moved:.0f} x flow_at')]


#: Pairs of runs (one of each part) in the noise-cost rows, and inputs per run.
NOISE_PAIRS = 21
NOISE_INPUTS = 1000


def _cpu_per_input(config, t, w, f) -> float:
    """
    CPU seconds per ``Emulator.update`` of a fresh emulator of ``config`` over the samples.

    The calling thread's CPU: the process's would count OpenBLAS's workers, which spin for a
    while after the set-up's linear algebra (the loops rows read 2x slow with them).
    """
    emulator = Emulator(config, 'slow')
    start = time.thread_time()
    for sample in zip(t, w, f):
        emulator.update(*sample)
    return (time.thread_time() - start) / len(t)


def _paired_cost(base: Config, other: Config) -> tuple[float, float, float]:
    """
    Return the best CPU per input (s) of ``base`` and ``other``, and the median pair's ratio.

    ``NOISE_PAIRS`` pairs of runs, one of each part back to back, after a warm-up of both (a
    shared host's speed drifts by tens of percent within a minute, the pair sees one speed).
    """
    t, w, f = _input_samples(NOISE_INPUTS / INPUT_RATE)
    for config in (base, other):
        _cpu_per_input(config, t, w, f)  # kernels compiled and loaded, set-up cached
    pairs = [(_cpu_per_input(base, t, w, f), _cpu_per_input(other, t, w, f))
             for _ in range(NOISE_PAIRS)]
    return (min(a for a, _ in pairs), min(b for _, b in pairs),
            float(np.median([b / a for a, b in pairs])))


def noise_cost() -> list[Row]:
    """
    CPU per input of the slow model, the fabricated part noiseless and with its noise on.

    Issue 14's target: every noise term and the 100 Hz filter (config/fabricated.yaml) within
    25 % of the same part without noise, readout filter or LSB. ``NOISE_PAIRS`` pairs of
    runs, one of each part back to back; the ratio is the median of the pairs' (a shared
    host's speed drifts by tens of percent within a minute, the pair sees one speed), the
    costs the best runs.
    """
    noisy = load_config('fabricated')
    quiet = replace(noisy, noise=Noise(), readout=ReadoutChain())
    base, cost, ratio = _paired_cost(quiet, noisy)
    section = 'noise (issue 14), slow model, 1 kHz input'
    return [Row(section, 'fabricated part without noise, filter or LSB: CPU per input',
                f'{base * 1e6:.3g} us', '', 'best run'),
            Row(section, 'with every noise term, the 100 Hz filter and the LSB',
                f'{cost * 1e6:.3g} us', '', 'best run'),
            target_row(section, f'noisy over noiseless (CPU per input, median of {NOISE_PAIRS} '
                       'pairs)', ratio, 'x', 1.25, higher_is_better=False)]


def _vibration_tones(drive_hz: float) -> list[dict]:
    """Return the vibration row's tones: at and 30 Hz off the drive, and two low ones."""
    return [{'axis': 'E1', 'amplitude_g': 1.0, 'frequency_hz': 'drive', 'phase_rad': 0.5},
            {'axis': 'E2', 'amplitude_g': 1.0, 'frequency_hz': drive_hz + 30.0, 'phase_rad': 0.0},
            {'axis': 'E1', 'amplitude_g': 5.0, 'frequency_hz': 60.0, 'phase_rad': 0.0},
            {'axis': 'E3', 'amplitude_g': 5.0, 'frequency_hz': 120.0, 'phase_rad': 1.0}]


def vibration_cost() -> list[Row]:
    """
    CPU per input of the slow model with vibration on and off (issue 25), pairs as for noise.

    The fabricated part without its noise; on: a tone at the drive and one 30 Hz off it (the
    envelope forcing), tones at 60 and 120 Hz in plane and on E3 (quasi-static), which the
    8-period step resolves. Target: within 2x of the same part without them.
    """
    quiet = replace(load_config('fabricated'), noise=Noise(), readout=ReadoutChain())
    data = quiet.to_dict()
    data['vibration'] = {'tones': _vibration_tones(quiet.w_d / (2 * math.pi))}
    shaken = config_from_dict(data)
    base, cost, ratio = _paired_cost(quiet, shaken)
    steps = slow.SlowStepper(shaken).max_step / slow.SlowStepper(quiet).max_step
    section = 'vibration (issue 25), slow model, 1 kHz input'
    return [Row(section, 'fabricated part without noise: CPU per input',
                f'{base * 1e6:.3g} us', '', 'best run'),
            Row(section, 'slow with vibration: 2 drive-band and 2 low tones',
                f'{cost * 1e6:.3g} us', '', f'best run; step x {steps:.3g}'),
            target_row(section, f'with vibration over without (CPU per input, median of '
                       f'{NOISE_PAIRS} pairs)', ratio, 'x', 2.0, higher_is_better=False)]


#: The loops rows' rounds (one run of each part a round; the best counts) and their drive
#: loop's noises.
LOOP_RUNS = 8
DRIVE_NOISE = {'amplitude_noise': 1e-4, 'phase_noise': 1e-5}


def _moving_drive(config: Config) -> Config:
    """Return ``config`` with its drive loop on and noisy (``DRIVE_NOISE``): it moves."""
    data = config.to_dict()
    data.setdefault('electronics', {})['drive_loop'] = {'enabled': True, **DRIVE_NOISE}
    return config_from_dict(data)


def loops_cost() -> list[Row]:
    """
    Real-time factors of the slow model with the electronics loops (issue 26), 1 kHz input.

    The shipped closed-loop parts without their noise, filter and LSB: nulling
    (``closed_loop``), force rebalance (``rebalanced``), the fabricated part's drive loop
    moving (its noises, ``DRIVE_NOISE``), and every loop on (force rebalance, whose quadrature
    command nulls, and the moving drive). Target: all loops at least 100x real time. The
    parts run in rounds, one run of each a round, so that each one's cost against the open
    loop's is taken at one speed of the host (which moves by 2-3x within minutes).
    """
    t, w, f = _input_samples(NOISE_INPUTS / INPUT_RATE)

    def quiet(name: str) -> Config:
        return replace(load_config(name), noise=Noise(), readout=ReadoutChain())

    parts = {'open loop (fabricated)': quiet('fabricated'),
             'quadrature nulling (closed_loop)': quiet('closed_loop'),
             'force rebalance (rebalanced)': quiet('rebalanced'),
             'drive loop, noisy (fabricated)': _moving_drive(quiet('fabricated')),
             'all loops: rebalance and a noisy drive': _moving_drive(quiet('rebalanced'))}
    for config in parts.values():
        _cpu_per_input(config, t, w, f)  # compiled, set up
    costs = np.array([[_cpu_per_input(config, t, w, f) for config in parts.values()]
                      for _ in range(LOOP_RUNS)])
    best = costs.min(axis=0)
    relative = np.median(costs / costs[:, :1], axis=0)
    section = 'electronics loops (issue 26), slow model, 1 kHz input'
    rows = [Row(section, f'{name}: real-time factor', f'{1 / (INPUT_RATE * cost):.3g} x', '',
                f"best of {LOOP_RUNS}; cost {ratio:.2f}x the open loop's (median of rounds)")
            for name, cost, ratio in zip(list(parts)[:-1], best[:-1], relative[:-1])]
    last = list(parts)[-1]
    return rows + [target_row(section, f'{last}: real-time factor (cost {relative[-1]:.2f}x '
                              "the open loop's)", 1 / (INPUT_RATE * best[-1]), 'x', 100.0)]


def rows() -> list[Row]:
    """Return every model row."""
    return (slow_vs_full() + cost_growth() + real_time() + noise_cost() + vibration_cost()
            + loops_cost() + temperature_move())
