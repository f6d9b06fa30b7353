"""
Replay rows: messages per second of ``gyro-sim replay`` from a bag, and MCAP writing.

The bag is made here by ``gyro-sim simulate --out`` (slow model, 5 kHz inputs), then
replayed in this process through ``gyro_sim.cli.main`` (the command's own code path, without
the interpreter's start-up). A cProfile of one replay goes to ``build/bench/replay_profile.txt``:
the rows name where the time goes from it. ``gyro-sim simulate --config fabricated --out
run.csv`` gives the real-time factor it prints of its run (the noisy part through the node's
processing, the file's writing after it).
"""

import contextlib
import cProfile
import io
from pathlib import Path
import pstats
import re
import time

import numpy as np
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import serialize_message
from table import best_time, Row, target_row
import yaml

from gyro_sim import cli
from gyro_sim.bag import topics
from gyro_sim.bag.reader import BagReader
from gyro_sim.bag.writer import BagWriter
from gyro_sim.model import inputs, slow
from gyro_sim.model.emulator import Emulator
from gyro_sim.resources import load_config
from gyro_sim.ros import recording, replay
from gyro_sim.ros.processor import Processor

DURATION = 2.0  # s of inputs in the replayed bag
SAMPLE_RATE = 5000.0  # Hz, as the golden bags
WRITE_COUNT = 20000  # Imu messages in the MCAP write rows


def _gyro_sim(*argv: str) -> float:
    """Run ``gyro-sim ARGV`` in this process, quietly; return its wall time."""
    out = io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        status = cli.main(list(argv))
    wall = time.perf_counter() - start
    if status != 0:
        raise RuntimeError(f'gyro-sim {" ".join(argv)} exited {status}:\n{out.getvalue()}')
    return wall


def _csv_factor(work: Path, repeat: int = 3) -> float:
    """Return the largest real-time factor ``gyro-sim simulate`` prints of 10 s to a CSV."""
    scenario = work / 'csv_scenario.yaml'
    scenario.write_text(yaml.safe_dump({'duration': 10.0, 'sample_rate': 1000.0, 'inputs': {
        'angular_velocity': [{'t': 0.0, 'value': [0.5, 0.0, 0.0]}]}}))
    factors = []
    for _ in range(repeat):
        out = io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
            cli.main(['simulate', str(scenario), '--config', 'fabricated', '--out',
                      str(work / 'run.csv')])
        factors.append(float(re.search(r'real-time factor ([0-9.e+]+)', out.getvalue())[1]))
    return max(factors)


def _make_bag(work: Path) -> Path:
    scenario = work / 'replay_scenario.yaml'
    rows = [{'t': float(t), 'value': [float(8.0 * np.sin(2 * np.pi * 50 * t)), 2.0, 20.0]}
            for t in np.arange(0.0, DURATION + 1e-9, 1e-3)]
    scenario.write_text(yaml.safe_dump({'duration': DURATION, 'sample_rate': SAMPLE_RATE,
                                        'inputs': {'angular_velocity': rows}}))
    bag = work / 'replay.mcap'
    _gyro_sim('simulate', str(scenario), '--out', str(bag))
    return bag


#: Where a replay's time goes: (label, file suffix, function) of cumulative profile entries.
PARTS = (('bag reading', 'bag/reader.py', 'messages'),
         ('CDR decoding', 'ros/replay.py', '_decode_many'),
         ('Processor.process_many', 'ros/processor.py', 'process_many'),
         ('of which Emulator.run', 'model/emulator.py', 'run'),
         ('of which output CDR', 'ros/conversions.py', 'fill_many'))


def _profile_replay(bag: Path, out: Path) -> str:
    """Profile one replay into ``out``; return the shares of its parts (cumulative time)."""
    profiler = cProfile.Profile()
    profiler.enable()
    _gyro_sim('replay', str(bag))
    profiler.disable()
    text = io.StringIO()
    stats = pstats.Stats(profiler, stream=text)
    stats.sort_stats('cumulative').print_stats(40)
    stats.sort_stats('tottime').print_stats(25)
    out.write_text(text.getvalue())
    cumulative = {(file, name): row[3] for (file, _, name), row in stats.stats.items()}

    def total(suffix, name):
        return sum(t for (file, func), t in cumulative.items()
                   if func == name and file.endswith(suffix))

    whole = total('cli/replay.py', 'run')
    return ', '.join(f'{label} {total(suffix, name) / whole:.0%}'
                     for label, suffix, name in PARTS)


def _write_rate(path: Path, serialized: bool) -> tuple[float, float]:
    msg = recording.input_message(0, np.array([1.0, 2.0, 3.0]), np.array([0.0, 0.0, 9.8]))
    data = serialize_message(msg)

    def once():
        with BagWriter(path) as writer:
            writer.add_topic(topics.INPUT_IMU, topics.IMU_TYPE, qos_profile_sensor_data)
            for k in range(WRITE_COUNT):
                if serialized:
                    writer.write_serialized(topics.INPUT_IMU, data, k, k)
                else:
                    writer.write(topics.INPUT_IMU, msg, k, k)

    wall = best_time(once, 2)
    return WRITE_COUNT / wall, WRITE_COUNT * len(data) / wall / 1e6


def _pieces(bag: Path) -> list[Row]:
    """Return rows of the replay's parts alone, per message and batched side by side."""
    section = 'replay offline (slow model)'
    reader = BagReader(bag, lambda text: None)
    read = best_time(lambda: sum(1 for _ in BagReader(bag, lambda text: None).messages()), 2)
    records = list(reader.messages())
    setup = recording.recorded_setup(reader)
    inputs = [m for m in records if m.topic in topics.INPUT_SOURCES]
    one = best_time(lambda: [replay._decode(reader, m) for m in inputs], 2)
    bulk = best_time(lambda: replay._decode_many(reader, inputs), 2)
    items = [(topics.INPUT_SOURCES[m.topic], fields, m.log_time)
             for m, fields in zip(inputs, replay._decode_many(reader, inputs))]

    def per_message():
        node = Processor(*setup, cdr=True)
        for item in items:
            node.process_fields(*item)

    def batched():
        node = Processor(*setup, cdr=True)
        for start in range(0, len(items), replay.BATCH):
            node.process_many(items[start:start + replay.BATCH])

    single, many = best_time(per_message, 2), best_time(batched, 2)
    n = len(inputs)
    return [Row(section, f'bag reading alone ({len(records)} records, 5 per input)',
                f'{n / read:.3g} inputs/s', '', f'{read / len(records) * 1e6:.2f} us a record'),
            Row(section, 'Imu CDR decoding: one by one / in bulk (cdr.imu_many)',
                f'{n / one:.3g} / {n / bulk:.3g} inputs/s', '', f'{one / bulk:.1f}x'),
            Row(section, 'Processor: process_fields per input / process_many (Emulator.run)',
                f'{n / single:.3g} / {n / many:.3g} inputs/s', '', f'{single / many:.2f}x')]


def _model_ceiling() -> tuple[float, float]:
    """Inputs/s of the slow model alone at the bag's rate: Emulator.update, SlowStepper.run."""
    config = load_config('default')
    t = np.arange(int(DURATION * SAMPLE_RATE) + 1) / SAMPLE_RATE
    w = np.column_stack([8.0 * np.sin(2 * np.pi * 50 * t), 2.0 + 0 * t, 20.0 + 0 * t])
    f = np.tile((0.0, 0.0, 9.80665), (len(t), 1))

    def updates():
        emu = Emulator(config, 'slow')
        for sample in zip(t, w, f):
            emu.update(*sample)

    segs = inputs.linear_segments(config.scaling, t, w, f)
    tau = config.scaling.w_t * (t - t[0])
    stepper = slow.SlowStepper(config)
    x0 = stepper.initial(np.zeros(6), segs[0, 1:4])
    stepper.run(x0.copy(), tau[:2], segs[:1])
    return (len(t) / best_time(updates, 2),
            len(t) / best_time(lambda: stepper.run(x0.copy(), tau, segs), 3))


def rows(work: Path) -> list[Row]:
    """Return the replay and MCAP rows; ``work`` holds the bag and the profile."""
    work.mkdir(parents=True, exist_ok=True)
    section = 'replay offline (slow model)'
    _make_bag(work)  # once first: the kernels compiled, if the model just changed
    start = time.perf_counter()
    bag = _make_bag(work)
    inputs = int(DURATION * SAMPLE_RATE) + 1
    record = inputs / (time.perf_counter() - start)
    replay = inputs / min(_gyro_sim('replay', str(bag)) for _ in range(2))
    check = inputs / _gyro_sim('replay', str(bag), '--check')
    top = _profile_replay(bag, work / 'replay_profile.txt')
    out = [target_row(section, f'gyro-sim replay, {inputs} inputs at {SAMPLE_RATE / 1e3:g} kHz '
                      '(input messages; the bag holds 4 outputs per input too)', replay,
                      'msg/s', 50000),
           Row(section, 'gyro-sim replay --check', f'{check:.3g} msg/s'),
           Row(section, 'gyro-sim simulate --out (model + 5 messages written per input)',
               f'{record:.3g} msg/s'),
           target_row(section, 'gyro-sim simulate --config fabricated --out run.csv, 10 s at '
                      '1 kHz: the real-time factor it prints (its run, best of 3)',
                      _csv_factor(work), 'x', 100),
           Row(section, 'replay profile (cProfile, cumulative)', top, '',
               'build/bench/replay_profile.txt')] + _pieces(bag)
    per_update, batch = _model_ceiling()
    out += [Row(section, 'model alone: Emulator.update per input (5 kHz samples)',
                f'{per_update:.3g} inputs/s', '', f'{per_update / replay:.1f}x the replay'),
            Row(section, 'model alone: SlowStepper.run, all inputs in one call',
                f'{batch:.3g} inputs/s', '', f'{batch / replay:.0f}x the replay')]
    for serialized in (False, True):
        rate, mb = _write_rate(work / 'write.mcap', serialized)
        what = 'CDR bytes (write_serialized)' if serialized else 'Imu messages (serialize + write)'
        out.append(Row('MCAP write (zstd chunks)', f'{what}, {WRITE_COUNT}',
                       f'{rate:.3g} msg/s ({mb:.3g} MB/s of CDR)'))
    return out
