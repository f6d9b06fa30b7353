"""
``gyro-sim simulate`` and ``gyro-sim calibrate`` end to end, and the progress report.

``simulate`` writes what gyro_node publishes, a model-only run only when asked.
"""

import io
from pathlib import Path
import re
import subprocess
import sys

import numpy as np
import pytest

from gyro_sim import cli
from gyro_sim.bag import topics
from gyro_sim.bag.reader import BagReader
from gyro_sim.cli import calibrate, samples
from gyro_sim.model import electronics
from gyro_sim.model.emulator import FAULTS
from gyro_sim.progress import Progress
from gyro_sim.resources import load_config
from gyro_sim.ros import cdr, processor, recording

HEADER = ('t,rate_1,rate_2,quadrature_1,quadrature_2,in_phase_1,in_phase_2,faults,'
          'model_alpha,model_beta,model_z,model_in_phase_1,model_in_phase_2,model_quadrature_1,'
          'model_quadrature_2,true_rate_1,true_rate_2,true_rate_3')
COL = {name: k for k, name in enumerate(HEADER.split(','))}
SENSED = ['rate_1', 'rate_2', 'quadrature_1', 'quadrature_2', 'in_phase_1', 'in_phase_2']
RATE = 5.0  # rad/s about E1


def _scenario(tmp_path, duration: float, sample_rate: float, extra: str = '',
              name: str = 'scenario') -> str:
    path = tmp_path / f'{name}.yaml'
    path.write_text(f'duration: {duration}\nsample_rate: {sample_rate}\ninputs:\n'
                    f'  angular_velocity: [{{t: 0.0, value: [{RATE}, 0.0, 0.0]}}]\n{extra}')
    return str(path)


def _simulate(tmp_path, scenario: str, *options: str,
              header: str = HEADER) -> tuple[np.ndarray, str]:
    out = tmp_path / 'run.csv'
    assert cli.main(['simulate', scenario, *options, '--out', str(out)]) == 0
    text = out.read_text()
    assert text.splitlines()[0] == header
    return np.loadtxt(out, delimiter=',', skiprows=1, ndmin=2), text


def _summary_row(out: str, name: str) -> np.ndarray:
    line = next(line for line in out.splitlines() if line.strip().startswith(name))
    return np.array([float(v) for v in line.split()[-2:]])


def test_the_csv_columns_are_the_samples_module_s_and_documented():
    assert ','.join(samples.header()) == HEADER
    for name, ideal in zip(samples.header(), samples.header(model_only=True)):
        assert ideal == ('ideal_' + name if name in SENSED else name)
    assert all(unit is not None and meaning for _, unit, meaning in samples.COLUMNS)


def test_slow_run_writes_every_column_and_settles_on_the_true_rate(tmp_path, capsys):
    # 0.1 s is over six tilt time constants 2 Q / w_t at the default device
    rows, _ = _simulate(tmp_path, _scenario(tmp_path, 0.1, 2000), '--model', 'slow')
    assert rows.shape == (201, 18)
    np.testing.assert_allclose(rows[:, COL['t']], np.arange(201) / 2000)
    np.testing.assert_array_equal(rows[:, COL['true_rate_1']:], [[RATE, 0.0, 0.0]] * 201)
    assert np.isfinite(rows).all() and not rows[:, COL['faults']].any()
    settled = rows[rows[:, COL['t']] >= 0.09]
    np.testing.assert_allclose(settled[:, COL['rate_1']], RATE, rtol=1e-2)
    assert np.abs(settled[:, COL['rate_2']]).max() < 1e-2 * RATE
    # the tilt that senses a rate about E1 is beta: it oscillates, alpha barely does
    assert np.abs(settled[:, COL['model_beta']]).max() > 100 * np.abs(
        settled[:, COL['model_alpha']]).max()
    out = capsys.readouterr().out
    assert 'model: slow' in out
    assert 'readout: what gyro_node publishes: noise off, filter none, LSB none' in out
    np.testing.assert_allclose(_summary_row(out, 'rate estimate'),
                               rows[-1, [COL['rate_1'], COL['rate_2']]], rtol=1e-5)
    np.testing.assert_allclose(_summary_row(out, 'true rate'), [RATE, 0.0])
    assert 'CONTACT' not in out
    assert re.search(r'\(real-time factor [0-9.e+]+\), writing run.csv ', out)


def test_full_run_reads_nan_for_one_drive_period_then_the_rate(tmp_path, capsys):
    config = load_config('default')
    # start on the steady response, so that 0.02 s of the full model suffice
    z = electronics.calibrate(config).g1 * RATE
    initial = f'initial: {{beta: {z.real:.9e}, beta_rate: {z.imag * config.w_d:.9e}}}\n'
    rows, text = _simulate(tmp_path, _scenario(tmp_path, 0.02, 20000, initial),
                           '--model', 'full')
    assert rows.shape == (401, 18)
    period = 2 * np.pi / config.w_d
    early = rows[:, COL['t']] < period * (1 - 1e-9)
    assert early.any() and not early.all()
    assert np.isnan(rows[early][:, [COL[c] for c in SENSED]]).all()
    assert text.splitlines()[1].split(',')[COL['rate_1']] == 'nan'
    later = rows[~early]
    assert np.isfinite(later).all()
    np.testing.assert_allclose(later[:, COL['rate_1']], RATE, rtol=1e-2)
    assert rows[0, COL['model_beta']] == pytest.approx(z.real)
    assert 'model: full' in capsys.readouterr().out


def test_a_tilt_beyond_the_gap_is_reported_as_contact(tmp_path, capsys):
    config = load_config('default')
    tilt = 1.5 * config.device.gap / config.device.radius
    scenario = _scenario(tmp_path, 0.01, 1000, f'initial: {{beta: {tilt:.6e}}}\n')
    rows, _ = _simulate(tmp_path, scenario)
    assert rows[0, COL['faults']] == FAULTS.index(('contact',))
    contact = [line for line in capsys.readouterr().out.splitlines() if 'CONTACT' in line]
    assert len(contact) == 1 and contact[0].startswith('CONTACT: the rim reaches the substrate')


def test_with_the_drive_off_nothing_is_sensed_and_the_command_says_so(tmp_path, capsys):
    scenario = _scenario(tmp_path, 0.01, 1000, 'drive: {amplitude: 0.0}\n'
                                               'initial: {alpha: 1.0e-3}\n')
    assert cli.main(['simulate', scenario, '--out', str(tmp_path / 'run.csv')]) == 2
    err = capsys.readouterr().err
    assert 'the drive is off' in err and err.count('\n') == 1
    assert not (tmp_path / 'run.csv').exists()


def _published(path) -> np.ndarray:
    """Return the E1, E2 rates of the gyro/imu messages a recording holds, in order."""
    return np.array([cdr.imu_rate_values(m.data)[:2] for m in BagReader(path, pytest.fail)
                     .messages() if m.topic == topics.OUTPUT_GYRO_IMU])


STEP = ('inputs:\n  angular_velocity: [{t: 0.0, value: [0, 0, 0]}, '
        '{t: 0.1, value: [2.0, -1.0, 0.5]}]\n')
WARMING = '  temperature: [{t: 0.0, value: 25.0}, {t: 0.3, value: 31.0}]\n'


@pytest.mark.parametrize('inputs', [STEP, STEP + WARMING], ids=['rates', 'temperature'])
def test_the_csv_holds_what_the_node_publishes_as_the_replay_of_the_recording(
        tmp_path, capsys, inputs):
    # the noisy fabricated part: turn-on bias, noise, the 100 Hz readout filter, the LSB
    path = tmp_path / 'scenario.yaml'
    path.write_text('duration: 0.3\nsample_rate: 1000\n' + inputs)
    a_csv, a_mcap, b_csv = tmp_path / 'a.csv', tmp_path / 'a.mcap', tmp_path / 'b.csv'
    for out in (a_csv, a_mcap):
        assert cli.main(['simulate', str(path), '--config', 'fabricated', '--out', str(out)]) == 0
    assert cli.main(['replay', str(a_mcap), '--out', str(b_csv)]) == 0
    capsys.readouterr()
    assert a_csv.read_text() == b_csv.read_text()  # every column, every digit
    rows = np.loadtxt(a_csv, delimiter=',', skiprows=1)
    published = _published(a_mcap)
    assert rows[:, [COL['rate_1'], COL['rate_2']]].tobytes() == published.tobytes()
    # and that is the noisy part's output, not the model's
    resolution = load_config('fabricated').readout.resolution
    rates = rows[:, [COL['rate_1'], COL['rate_2']]]
    assert np.abs(rates / resolution - np.round(rates / resolution)).max() < 1e-6  # the LSB
    ideal, _ = _simulate(tmp_path, str(path), '--config', 'fabricated', '--model-only',
                         header=','.join(samples.header(model_only=True)))
    assert np.abs(rates - ideal[:, [COL['rate_1'], COL['rate_2']]]).max() > 10 * resolution
    assert 'readout: model only (--model-only)' in capsys.readouterr().out


def test_a_model_only_run_is_the_part_without_its_noise_and_readout_chain(tmp_path, capsys):
    scenario = _scenario(tmp_path, 0.05, 1000)
    ideal, _ = _simulate(tmp_path, scenario, '--config', 'fabricated', '--model-only',
                         header=','.join(samples.header(model_only=True)))
    assert 'not what gyro_node publishes' in capsys.readouterr().out
    part = load_config('fabricated').mechanics()
    node = processor.Processor(part, {**recording.default_parameters(part)})
    times = np.arange(51) / 1000
    expected = recording.feed_samples(node, np.round(times * 1e9).astype(np.int64),
                                      np.tile([RATE, 0.0, 0.0], (51, 1)),
                                      np.tile([0.0, 0.0, 9.80665], (51, 1)))
    assert ideal.tobytes() == samples.reading_table(expected).tobytes()


@pytest.mark.parametrize(('content', 'key'), [
    ('duration: 0.1\nsample_rate: 100\ninputs: {specific_force: []}\n',
     'inputs.angular_velocity: missing'),
    ('duration: 0.1\nsample_rate: 100\ninputs:\n  angular_velocity: [{t: 0, value: [1, 2]}]\n',
     'inputs.angular_velocity[0].value'),
    ('duration: [0.1\n', 'not valid YAML'),
])
def test_a_bad_scenario_exits_2_with_one_line_naming_the_key(tmp_path, capsys, content, key):
    path = tmp_path / 'bad.yaml'
    path.write_text(content)
    assert cli.main(['simulate', str(path), '--out', str(tmp_path / 'run.csv')]) == 2
    captured = capsys.readouterr()
    assert captured.out == ''
    assert captured.err.count('\n') == 1
    assert captured.err.startswith(f'gyro-sim: error: {path}: ')
    assert key in captured.err
    assert 'Traceback' not in captured.err
    assert not (tmp_path / 'run.csv').exists()


@pytest.mark.parametrize(('out', 'message'), [
    ('missing/run.mcap', 'does not exist'),
    ('run.txt', "unknown output format '.txt'"),
    ('missing/run.csv', 'does not exist'),
])
def test_unsupported_outputs_are_refused_before_running(tmp_path, capsys, out, message):
    scenario = _scenario(tmp_path, 0.01, 1000)
    assert cli.main(['simulate', scenario, '--out', str(tmp_path / out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith('gyro-sim: error: ') and message in err and err.count('\n') == 1


def test_calibrate_prints_a_gain_line_per_axis_and_five_nonlinearity_rows(capsys):
    assert cli.main(['calibrate', '--config', 'default']) == 0
    lines = capsys.readouterr().out.splitlines()
    gains = electronics.calibrate(load_config('default'))
    gain_rows = [line for line in lines if re.match(r'[12]: Om[12] -> (alpha|beta)\s', line)]
    assert len(gain_rows) == 2
    for row, gain in zip(gain_rows, (gains.g1, gains.g2)):
        numbers = [float(v) for v in row.split()[4:]]
        assert len(numbers) == 8  # full |G|, phase; first order and Floquet |G|, phase, diff
        assert numbers[0] == pytest.approx(abs(gain), rel=1e-5)
        assert numbers[1] == pytest.approx(np.degrees(np.angle(gain)), abs=1e-3)
        assert 0 < numbers[4] < 0.1  # the leading order is off by a few percent
        assert numbers[7] < 1e-3     # the Floquet slow flow is matched to the full model
    start = next(i for i, line in enumerate(lines) if line.startswith('scale-factor'))
    table = [line.split() for line in lines[start:] if re.match(r'\s*\d', line)]
    assert [float(row[0]) for row in table] == [1, 10, 100, 300, 1000]
    assert float(table[0][1]) == pytest.approx(1.0, abs=1e-4)
    assert 'tilt natural frequency w_t/2pi (Hz)' in '\n'.join(lines)


def test_nonlinearity_rows_at_contact_are_marked(monkeypatch):
    monkeypatch.setattr(electronics, 'nonlinearity_table',
                        lambda config: [(1.0, 1.0, 1.0, 0.01), (1000.0, 0.5, 0.5, 1.2)])
    lines = calibrate.nonlinearity_lines(load_config('default'))
    assert not lines[-2].endswith('CONTACT')
    assert lines[-1].split()[-1] == 'CONTACT'


@pytest.mark.slow
def test_the_command_runs_as_a_program(tmp_path):
    scenario = _scenario(tmp_path, 0.01, 1000)
    command = [sys.executable, '-m', 'gyro_sim.cli', 'simulate', scenario, '--out', 'run.csv']
    # from here the installed package runs: in a fresh tree numba compiles its kernels first,
    # minutes on a slow host (docs/performance.md "Setup and test times")
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / 'run.csv').read_text().splitlines()[0] == HEADER
    assert 'rate estimate' in result.stdout
    (tmp_path / 'scenario.yaml').write_text('duration: 0.01\n')
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert result.stderr.startswith('gyro-sim: error: ') and result.stderr.count('\n') == 1


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _feed(progress: Progress, clock: FakeClock, steps: int = 100, dt: float = 0.05) -> None:
    for i in range(1, steps + 1):
        clock.now += dt
        progress(i / steps)


def test_progress_in_a_pipe_prints_at_most_ten_lines():
    clock, stream = FakeClock(), io.StringIO()
    with Progress('simulate', stream, tty=False, delay=0.0, clock=clock) as progress:
        _feed(progress, clock)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 10
    assert lines[3] == 'simulate: 40% (2.0 s)'
    assert lines[-1] == 'simulate: 100% (5.0 s)'


def test_progress_stays_quiet_for_short_runs():
    clock, stream = FakeClock(), io.StringIO()
    with Progress('simulate', stream, tty=True, delay=10.0, clock=clock) as progress:
        _feed(progress, clock)
    assert stream.getvalue() == ''


def test_progress_on_a_terminal_redraws_one_line_and_always_ends_it():
    clock, stream = FakeClock(), io.StringIO()
    with pytest.raises(RuntimeError), Progress('simulate', stream, tty=True, delay=0.0,
                                               clock=clock) as progress:
        clock.now = 1.0
        progress(0.25)
        raise RuntimeError('the computation failed')
    text = stream.getvalue()
    assert text.startswith('\rsimulate: [') and text.endswith('\n')
    assert text.count('\n') == 1
    assert ' 25%' in text and '1.0 s elapsed' in text and 'ETA 3.0 s' in text


def _calibrate(capsys, name: str) -> tuple[str, dict[str, list[str]]]:
    """Run ``gyro-sim calibrate --config name``: its output and its error rows by name."""
    assert cli.main(['calibrate', '--config', name]) == 0
    out = capsys.readouterr().out
    return out, {line[:44].strip(): line[44:].split() for line in out.splitlines()
                 if line[:44].strip() and len(line[44:].split()) == 4}


def test_calibrate_prints_the_errors_of_a_fabricated_part_beside_their_closed_forms(capsys):
    _, rows = _calibrate(capsys, 'fabricated')
    model_1, closed_1, model_2, closed_2 = map(float, rows['cross-axis sensitivity (%)'])
    assert 0.3 < model_1 < 3 and 0.3 < model_2 < 3  # a real part's cross-axis sensitivity
    assert closed_1 == pytest.approx(model_1, rel=0.05)
    assert closed_2 == pytest.approx(model_2, rel=0.05)
    bias = [float(v) for v in rows['zero-rate bias, raw (rad/s)']]
    assert abs(bias[0]) > 1e-3 and bias[1] == pytest.approx(bias[0], rel=0.05)
    assert rows['zero-rate bias, trimmed (rad/s)'][1] == '-'
    assert float(rows['zero-rate bias, trimmed (rad/s)'][0]) == 0.0


def test_calibrate_prints_a_rebalanced_part_as_its_command_reads_it(capsys):
    """Force rebalance: the rate per unit command and the errors the loop leaves, closed forms."""
    out, rows = _calibrate(capsys, 'rebalanced')
    model_1, closed_1, model_2, closed_2 = map(float, rows['zero-rate bias, raw (rad/s)'])
    assert closed_1 == pytest.approx(model_1, rel=2e-3) and model_1 < 0
    assert closed_2 == pytest.approx(model_2, rel=2e-3) and model_2 > 0
    assert all(abs(float(v)) < 1e-3 for v in rows['cross-axis sensitivity (%)'])
    per_command = [line.split() for line in out.splitlines()
                   if line.startswith(calibrate.AXES) and len(line.split()) == 7]
    assert [float(row[-1]) for row in per_command] == pytest.approx([5e-4, 5e-4], abs=1e-4)


def test_the_scenario_doc_names_every_column():
    doc = (Path(__file__).resolve().parent.parent / 'docs' / 'scenarios.md').read_text()
    for name in samples.header():
        assert f'`{name}`' in doc, name
