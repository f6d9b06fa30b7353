"""
Ensemble rows: a Monte Carlo batch of N devices against N single runs, cost per device.

The single run is what a Monte Carlo without the batch does per device: an ``Emulator``
(slow model) fed the samples one ``update`` at a time. Both build each device's slow flow and
calibration (its setup), which the batch cannot share: every device has its own. The set-up
is computed, not loaded: the on-disk set-up cache points at an empty folder for these rows.
"""

import os
import subprocess
import sys
import time

import numpy as np
from table import empty_setup_cache, Row

from gyro_sim.model import electronics, ensemble, slow
from gyro_sim.model.emulator import Emulator
from gyro_sim.resources import load_config

SIGMA = {'q_tilt': 0.1, 'spring_stiffness': 0.02, 'torsion_stiffness': 0.05}
DURATION = 10.0  # s of 1 kHz input per device
SIZES = (1, 4, 16, 64)
SINGLES = 3  # devices run singly to price a single run
WARM = 16  # batch re-run with its setup cached (slow_flow keeps 32 configurations)

_SETUP_CHILD = """
import sys, time
from gyro_sim.model import electronics, ensemble, slow
from gyro_sim.resources import load_config
configs = ensemble.spread(load_config('default'), eval(sys.argv[1]), 9, seed=7)
slow.SlowStepper(configs[0]), electronics.calibrate(configs[0])
start = time.perf_counter()
for device in configs[1:]:
    slow.SlowStepper(device), electronics.calibrate(device)
print((time.perf_counter() - start) / 8)
"""


def _samples():
    t = np.arange(int(DURATION * 1000) + 1) / 1000.0
    w = np.column_stack([5.0 * np.sin(2 * np.pi * 10 * t), 2.0 * np.ones(len(t)),
                         np.zeros(len(t))])
    f = np.tile((0.0, 0.0, 9.80665), (len(t), 1))
    return t, w, f


def _setup(configs):
    start = time.perf_counter()
    for device in configs:
        slow.SlowStepper(device)
        electronics.calibrate(device)
    return (time.perf_counter() - start) / len(configs)


def _setup_one_blas_thread():
    env = dict(os.environ, OPENBLAS_NUM_THREADS='1')
    out = subprocess.run([sys.executable, '-c', _SETUP_CHILD, repr(SIGMA)], env=env,
                         capture_output=True, text=True, check=True)
    return float(out.stdout)


def rows() -> list[Row]:
    """Return the ensemble rows: per-device cost of the batch vs N, and of single runs."""
    with empty_setup_cache():  # the child below inherits it
        return _rows()


def _rows() -> list[Row]:
    config = load_config('default')
    t, w, f = _samples()
    ensemble.run(ensemble.spread(config, SIGMA, 1, seed=99), t[:3], w[:3], f[:3])  # compile
    section = f'ensemble ({DURATION:g} s of 1 kHz input per device, slow model)'
    singles = ensemble.spread(config, SIGMA, SINGLES, seed=1000)
    setup = _setup(singles)  # then cached, so the runs below are stepping only
    start = time.perf_counter()
    for device in singles:
        emu = Emulator(device, 'slow')
        for sample in zip(t, w, f):
            emu.update(*sample)
    stepping = (time.perf_counter() - start) / SINGLES
    single = setup + stepping
    out = [Row(section, 'single run per device: setup (slow flow, calibration) + stepping',
               f'{single * 1e3:.4g} ms = {setup * 1e3:.3g} + {stepping * 1e3:.4g}')]
    for n in SIZES:
        configs = ensemble.spread(config, SIGMA, n, seed=n)
        start = time.perf_counter()
        ensemble.run(configs, t, w, f)
        per_device = (time.perf_counter() - start) / n
        out.append(Row(section, f'batch of N = {n}, per device (setup included)',
                       f'{per_device * 1e3:.4g} ms', 'far below a single run',
                       f'{single / per_device:.1f}x cheaper',
                       'met' if single / per_device >= 5 else 'NOT met'))
    configs = ensemble.spread(config, SIGMA, WARM, seed=WARM)
    ensemble.run(configs, t[:3], w[:3], f[:3])  # their setup, now cached
    start = time.perf_counter()
    ensemble.run(configs, t, w, f)
    warm = (time.perf_counter() - start) / WARM
    out.append(Row(section, f'batch of N = {WARM}, per device, setup cached (stepping only)',
                   f'{warm * 1e3:.3g} ms', 'far below single stepping',
                   f'{stepping / warm:.0f}x cheaper', 'met' if stepping / warm >= 5 else
                   'NOT met'))
    out.append(Row(section, 'setup per device with OPENBLAS_NUM_THREADS=1',
                   f'{_setup_one_blas_thread() * 1e3:.3g} ms', '', f'{setup * 1e3:.3g} ms '
                   'with the default BLAS threads'))
    return out
