"""
The lot (``gyro_sim.lot``, ``gyro-sim lot``): draws, batches on Dask, the table and its summary.

A lot's table must not depend on how it ran: in this process batch after batch, on a
``LocalCluster`` of two worker processes, and through ``gyro-sim lot`` on a real
``dask scheduler`` plus ``dask worker`` started here as processes, the rows are equal bit for
bit. A worker killed mid-run loses and duplicates no device. The summary's statistics and
yields are checked against the table itself; the spread file's errors name key and reason.
"""

import json
import os
from pathlib import Path
import signal
import socket
import subprocess
import sys

from distributed import Client
import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from gyro_sim.errors import ConfigError
from gyro_sim.lot import dispatch, figures, summary
from gyro_sim.lot.spread import draw, read_spread, spread_from_dict
from gyro_sim.model import imperfections
from gyro_sim.model.params import STANDARD_GRAVITY
from gyro_sim.resources import config_path, load_config

REPO_ROOT = Path(__file__).resolve().parents[1]
CONFIG = load_config('fabricated')
SPREAD_FILE = config_path('lot_spread')
SPREAD = read_spread(SPREAD_FILE)
DEVICES = 12
BATCH = 2
DASK = [str(Path(sys.executable).with_name('dask'))]


def _lot(batch: int = BATCH) -> dispatch.Lot:
    return dispatch.Lot(CONFIG, SPREAD, DEVICES, figures.TESTS, batch)


@pytest.fixture(scope='module')
def reference():
    """Run the lot in this process, in batches of 5 (so other batchings must agree)."""
    return dispatch.run_lot(_lot(batch=5))


def _assert_same_rows(table, reference):
    assert table.column_names == reference.column_names
    assert table.num_rows == reference.num_rows
    for name in reference.column_names:
        a, b = table.column(name).to_numpy(), reference.column(name).to_numpy()
        assert np.array_equal(a, b, equal_nan=True), name


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def test_device_depends_on_seed_and_index_alone():
    a, record_a = draw(CONFIG, SPREAD, 7)
    b, record_b = draw(CONFIG, SPREAD, 7)
    assert a == b and record_a == record_b
    other, record_other = draw(CONFIG, SPREAD, 8)
    assert other.device != a.device and record_other != record_a
    # a shared factor moves its parameters together, by its exponents
    only_thickness = spread_from_dict({'seed': 3, 'factors': {'thickness': {
        'sigma': 0.05, 'exponents': {'mass': 1.0, 'torsion_stiffness': 3.0}}}})
    part, record = draw(CONFIG, only_thickness, 0)
    rel = record['factor_thickness']
    assert rel != 0.0
    assert part.device.mass == pytest.approx(CONFIG.device.mass * (1 + rel), rel=1e-14)
    assert part.device.torsion_stiffness == pytest.approx(
        CONFIG.device.torsion_stiffness * (1 + rel)**3, rel=1e-14)
    assert part.device.q_tilt == CONFIG.device.q_tilt  # not listed: untouched
    # the lot's seed changes every device
    reseeded = spread_from_dict({'seed': 4, 'factors': {'thickness': {
        'sigma': 0.05, 'exponents': {'mass': 1.0, 'torsion_stiffness': 3.0}}}})
    assert draw(CONFIG, reseeded, 0)[1]['factor_thickness'] != rel


def test_table_is_complete_sorted_and_has_units(reference):
    assert reference.column('device').to_pylist() == list(range(DEVICES))
    names = set(reference.column_names)
    assert {f.name for f in figures.FIGURES} <= names
    assert {'factor_thickness', 'mass', 'q_tilt', 'mass_offset_3', 'pickoff_angle'} <= names
    field = reference.schema.field
    assert field('mass').metadata[b'unit'] == b'kg'
    assert field('mass_offset_1').metadata[b'unit'] == b'm'
    assert field('bias_raw_1').metadata[b'unit'] == b'rad/s'
    assert reference.schema.metadata[b'seed'] == str(SPREAD.seed).encode()
    # the devices differ, and each figure is finite
    for f in figures.FIGURES:
        x = reference.column(f.name).to_numpy()
        assert np.all(np.isfinite(x)), f.name
    assert np.std(reference.column('bias_raw_2').to_numpy()) > 1e-3
    # the trim is what the slow model's record reads at rest: the trimmed bias is near 0
    assert np.all(np.abs(reference.column('bias_static_1').to_numpy()) < 1e-3)
    # settling in about 3.5 rotor time constants 2Q/w_t, Q drawn
    settle = reference.column('settling_time_1').to_numpy()
    tau = 2 * reference.column('q_tilt').to_numpy() / CONFIG.w_t
    assert np.all((settle > 2 * tau) & (settle < 6 * tau))
    # the thermomechanical floor (about 1.2e-4 rad/s/sqrt(Hz) for this rotor, MODEL.md 9)
    # goes as sqrt(damping) ~ 1 / sqrt(Q)
    density = reference.column('noise_thermomechanical').to_numpy()
    assert np.all((density > 0.6e-4) & (density < 2.4e-4))
    q = reference.column('q_tilt').to_numpy()
    assert np.corrcoef(density, 1 / np.sqrt(q))[0, 1] > 0.9
    # the drive band: each part's lever on its drawn axial offset, -m d3 / (I3 Phi wd) per
    # m/s^2 (docs/vibration.md V2: 5e-4 for the nominal part; 1e-7 of other offsets' terms)
    parts = [draw(CONFIG, SPREAD, i)[0] for i in range(DEVICES)]
    d3 = np.array([part.imperfections.mass_offset[2] for part in parts])
    lead = np.array([imperfections.drive_band_rate(part)[0] for part in parts])
    for k in (1, 2):
        band = reference.column(f'drive_band_{k}').to_numpy()
        np.testing.assert_allclose(band, -np.sign(d3) * lead / STANDARD_GRAVITY, rtol=2e-3,
                                   atol=1e-7)
    # the shock at contact: under the quasi-static gap w_b^2 (2345 g for the nominal part)
    contact = reference.column('shock_contact').to_numpy()
    quasi = np.array([part.device.gap * part.w_b**2 for part in parts])
    assert np.all((contact > 0.9 * quasi) & (contact < quasi)) and np.std(contact / quasi) > 0
    # the rectified bias per g^2 of the datasheet's profile (slow model): a few 1e-6 rad/s at
    # 8.9 g rms on the nominal part, spread by each part's quadrature and bounce
    for k in (1, 2):
        vre = reference.column(f'rectification_{k}').to_numpy()
        assert np.all(np.isfinite(vre) & (np.abs(vre) < 1e-8)) and np.std(vre) > 0


def test_the_noise_density_columns_are_what_the_emulated_part_shows(reference):
    # device 3 of the table, emulated at rest through its 100 Hz readout: the rate noise
    # density well below the filter's band is the white density the table states
    from scipy.signal import welch

    from gyro_sim.model.emulator import Emulator

    part = draw(CONFIG, SPREAD, 3)[0]
    fs, n = 1000.0, 40_000
    t = np.arange(n) / fs
    run = Emulator(part).run(t, np.zeros((n, 3)), np.tile((0.0, 0.0, 9.80665), (n, 1)))
    for axis in range(2):
        f, psd = welch(run.rate[2000:, axis], fs=fs, nperseg=2000)
        band = (f >= 2.0) & (f <= 20.0)
        stated = reference.column(f'noise_density_{axis + 1}').to_numpy()[3]
        assert np.sqrt(psd[band].mean()) == pytest.approx(stated, rel=0.1)
    thermo = reference.column('noise_thermomechanical').to_numpy()
    assert np.all(reference.column('noise_density_1').to_numpy() > thermo)  # pickoff on


def test_summary_against_the_table(reference):
    result = summary.summarize(reference, figures.FIGURES, SPREAD.limits)
    assert result['devices'] == DEVICES
    for f in figures.FIGURES:
        x = reference.column(f.name).to_numpy()
        s = result['figures'][f.name]
        assert s['mean'] == pytest.approx(np.mean(x), rel=1e-12, abs=1e-300)
        assert s['std'] == pytest.approx(np.std(x, ddof=1), rel=1e-12, abs=1e-300)
        assert s['p50'] == pytest.approx(np.median(x), rel=1e-12, abs=1e-300)
        assert s['min'] <= s['p1'] <= s['p5'] <= s['p50'] <= s['p95'] <= s['p99'] <= s['max']
    rows = reference.to_pylist()
    everything = np.ones(DEVICES, dtype=bool)
    for limit, row in zip(SPREAD.limits, result['limits']):
        values = [r[limit.figure] for r in rows]
        if limit.absolute:
            ok = [abs(v) <= limit.high for v in values]
        else:
            ok = [(limit.low is None or v >= limit.low) and (limit.high is None or v <= limit.high)
                  for v in values]
        assert row['passed'] == sum(ok)
        assert row['yield'] == sum(ok) / DEVICES
        everything &= ok
    assert result['passed'] == int(everything.sum())
    assert 0 < result['passed'] < DEVICES  # the example spread has parts on both sides
    text = summary.markdown(result, 'lot')
    assert f'{DEVICES} devices' in text and r'`\|bias_raw_1\| <= 0.0873`' in text


def test_two_local_workers_give_the_same_table(reference):
    with dispatch.cluster(workers=2) as client:
        assert len(client.scheduler_info()['workers']) == 2
        table = dispatch.run_lot(_lot(), client)
    _assert_same_rows(table, reference)


def test_two_local_clusters_at_once_serve_http_on_free_loopback_ports(recwarn):
    # the scheduler's HTTP server, dashboard or not, took port 8787 by default: a second
    # cluster (the bench runs two) warned that it was in use
    with dispatch.cluster(workers=1) as one, dispatch.cluster(workers=1) as two:
        servers = [client.cluster.scheduler.http_server for client in (one, two)]
        ports = [[s.getsockname() for s in server._sockets.values()] for server in servers]
    assert not [w for w in recwarn if 'already in use' in str(w.message)]
    for addresses in ports:
        assert addresses and all(host == '127.0.0.1' and port != 8787
                                 for host, port in addresses)
    assert set(ports[0]).isdisjoint(ports[1])


def test_a_killed_worker_loses_and_duplicates_no_device(reference):
    with dispatch.cluster(workers=2) as client:
        pids = client.run(os.getpid)
        victim = sorted(pids.values())[0]
        killed = []

        def kill_once(done):
            if not killed:
                os.kill(victim, signal.SIGKILL)
                killed.append(done)

        table = dispatch.run_lot(_lot(), client, progress=kill_once)
        assert killed and killed[0] < DEVICES  # killed while batches were left
        client.wait_for_workers(2, timeout=60)
        assert victim not in client.run(os.getpid).values()  # the nanny started another
    _assert_same_rows(table, reference)


def test_cli_on_a_dask_scheduler_and_worker_processes(reference, tmp_path):
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    started = [subprocess.Popen(DASK + ['scheduler', '--host', '127.0.0.1', '--port', str(port),
                                        '--no-dashboard'], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        started.append(subprocess.Popen(
            DASK + ['worker', address, '--host', '127.0.0.1', '--nworkers', '1',
                    '--nthreads', '1', '--no-dashboard'], env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(address, timeout=60) as client:
            client.wait_for_workers(1, timeout=60)
        out = tmp_path / 'lot'
        run = subprocess.run(
            [sys.executable, '-m', 'gyro_sim.cli', 'lot', '--config', 'fabricated', '--spread',
             str(SPREAD_FILE), '--devices', str(DEVICES), '--batch', '3', '--scheduler',
             address, '--out', str(out)], env=env, capture_output=True, text=True,
            timeout=300)
        assert run.returncode == 0, run.stderr
        assert f'lot: {DEVICES} devices, yield' in run.stdout
    finally:
        for process in reversed(started):
            process.terminate()
        for process in reversed(started):
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
    _assert_same_rows(pq.read_table(out / 'lot.parquet'), reference)
    written = json.loads((out / 'summary.json').read_text())
    assert written == json.loads(json.dumps(
        summary.summarize(reference, figures.FIGURES, SPREAD.limits)))
    assert (out / 'summary.md').read_text().startswith('# Lot of 12 devices')
    for png in ('histograms.png', 'pairs.png'):
        assert (out / png).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize('changes, message', [
    ({'seed': -1}, r'^seed: expected an integer >= 0'),
    ({'what': 1}, r'^what: unknown section'),
    ({'device': {'q_tilt': 0.3}}, r'^device\.q_tilt: a relative sigma must be in \[0, 0\.2\)'),
    ({'device': {'quality': 0.1}}, r'^device\.quality: not a device parameter'),
    ({'factors': {'thickness': {'sigma': 0.02}}},
     r'^factors\.thickness\.exponents: a factor must move at least one parameter'),
    ({'factors': {'thickness': {'exponents': {'mass': 1}}}}, r'^factors\.thickness\.sigma: '
     'missing'),
    ({'factors': {'t': {'sigma': 0.02, 'exponents': {'mas': 1}}}},
     r'^factors\.t\.exponents\.mas: not a device parameter'),
    ({'factors': {'t': {'sigma': 0.02, 'exponents': {'mass': 'one'}}}},
     r'^factors\.t\.exponents\.mass: expected a finite number'),
    ({'imperfections': {'mass_offset': [1e-8, 1e-8]}},
     r'^imperfections\.mass_offset: expected 3 sigmas'),
    ({'imperfections': {'pickoff_angle': -1e-3}},
     r'^imperfections\.pickoff_angle: a standard deviation must be >= 0'),
    ({'imperfections': {'bow': 1e-3}}, r'^imperfections\.bow: not an imperfection'),
    ({'limits': {'bias_raw_1': {'max_abs': 0.1, 'min': 0}}},
     r'^limits\.bias_raw_1: max_abs excludes min and max'),
    ({'limits': {'bias_raw_1': {'min': 1, 'max': 0}}}, r'^limits\.bias_raw_1: min 1\.0 must be '
     'below max 0\\.0'),
    ({'limits': {'bias_raw_1': {'below': 1}}}, r'^limits\.bias_raw_1\.below: expected max_abs'),
])
def test_spread_file_errors_name_key_and_reason(changes, message):
    data = yaml.safe_load(SPREAD_FILE.read_text())
    data.update(changes)
    with pytest.raises(ConfigError, match=message):
        spread_from_dict(data)


def test_spread_file_errors_start_with_the_file(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('seed: 1\ndevice: {q_tilt: [0.1}\n')
    with pytest.raises(ConfigError, match=rf'^{bad}: not valid YAML: '):
        read_spread(bad)
    bad.write_text('seed: 1\ndevice: {q_tilt: nan}\n')
    with pytest.raises(ConfigError, match=rf'^{bad}: device\.q_tilt: expected a finite number'):
        read_spread(bad)


def test_cli_rejects_a_limit_on_a_figure_not_measured(tmp_path, capsys):
    from gyro_sim.cli import main

    status = main(['lot', '--spread', str(SPREAD_FILE), '--devices', '2', '--tests', 'rate',
                   '--out', str(tmp_path)])
    assert status == 2
    assert 'limits.g_sensitivity_max: not a figure of the tests rate' in capsys.readouterr().err


def test_the_tests_choose_the_columns():
    lot = dispatch.Lot(CONFIG, SPREAD, 2, ('tumble',), 2)
    columns = dispatch.run_batch(lot, 0, 2)
    measured = [name for name in columns if name.startswith('g_sensitivity')]
    assert measured == [f.name for f in figures.figures_of(('tumble',))]
    assert 'bias_raw_1' not in columns and 'bias_tc_1' not in columns
    with pytest.raises(ValueError, match="unknown test 'allan'"):
        figures.figures_of(('rate', 'allan'))


def test_incomplete_results_are_an_error():
    lot = dispatch.Lot(CONFIG, SPREAD, 3, ('rate',), 1)
    parts = [dispatch.run_batch(lot, 0, 1), dispatch.run_batch(lot, 0, 1),
             dispatch.run_batch(lot, 2, 3)]
    with pytest.raises(RuntimeError, match=r'missing \[1\], duplicated \[0\]'):
        dispatch._table(lot, parts)
