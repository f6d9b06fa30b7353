"""
``gyro-sim replay BAG``: run a recording's inputs through the node's processor again, offline.

The replay itself is :func:`gyro_sim.ros.replay.replay` (configuration, parameters and
initial state from the bag's metadata; every input with its recorded stamps; no DDS).
``--out`` writes the outputs as a new recording (``.mcap``) or as the CSV of ``gyro-sim
simulate`` (:mod:`gyro_sim.cli.samples`: the same columns, the published numbers exact).
``--check`` compares them with the recorded ones under the reproducibility
contract (:mod:`gyro_sim.bag.compare`, docs/reproducibility.md): within ``--rtol`` of each
quantity's scale; ``--exact`` asks for bit identity. It exits 1 when the check fails.
``--ros [--rate R] [--loop [--loop-offset]] [--clock]`` republishes the inputs over DDS
instead (:mod:`gyro_sim.ros.player`).
"""

import argparse
from pathlib import Path
import sys

from gyro_sim.bag.compare import RELATIVE_TOLERANCE
from gyro_sim.cli.report import print_check
from gyro_sim.cli.samples import board_header, board_table, reading_table, write_csv
from gyro_sim.errors import GyroSimError
from gyro_sim.progress import Progress
from gyro_sim.ros import board, player, processor, replay


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the arguments of ``gyro-sim replay``.

    :param parser: the subcommand's parser
    """
    parser.add_argument('bag', type=Path, metavar='BAG', help='an MCAP recording of gyro_sim')
    parser.add_argument('--offline', action='store_true', default=True,
                        help='run the model in this process, no DDS (the default)')
    parser.add_argument('--check', action='store_true',
                        help='compare with the outputs recorded in BAG; exit 1 if they differ')
    parser.add_argument('--rtol', type=_positive_float, default=RELATIVE_TOLERANCE,
                        metavar='REL',
                        help='with --check: largest deviation accepted, relative to each '
                        "quantity's scale (default: %(default)g, the cross-machine contract)")
    parser.add_argument('--exact', action='store_true',
                        help='with --check: ask for bit identity (same machine and stack)')
    parser.add_argument('--out', type=Path, metavar='FILE',
                        help='write the outputs to FILE: .mcap (a new recording) or .csv')
    parser.add_argument('--ros', action='store_true',
                        help='republish the inputs over DDS in real time, like ros2 bag play')
    parser.add_argument('--rate', type=float, default=1.0, metavar='R',
                        help='with --ros: playback speed (default: %(default)s)')
    parser.add_argument('--loop', action='store_true', help='with --ros: play again at the end')
    parser.add_argument('--loop-offset', action='store_true',
                        help="with --loop: shift the stamps of each pass by the bag's span, so "
                        'that time keeps increasing (without it, time jumps back each pass and '
                        'gyro_node restarts its emulation)')
    parser.add_argument('--clock', action='store_true',
                        help='with --ros: publish /clock with the recorded stamps')


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f'{text}: must be a positive number')
    return value


def _warn(text: str) -> None:
    print(f'gyro-sim: warning: {text}', file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """
    Replay the bag, write and check the outputs if asked, print the summary.

    :param args: the parsed command line
    :returns: 0, or 1 when ``--check`` finds a difference
    """
    if args.ros:
        if args.check or args.out is not None:
            raise GyroSimError('--ros republishes the inputs; --check and --out are offline')
        if args.loop_offset and not args.loop:
            raise GyroSimError('--loop-offset needs --loop')
        return player.play(args.bag, args.rate, args.loop, args.clock, replay.check_message,
                           args.loop_offset)
    if args.rate != 1.0 or args.loop or args.loop_offset or args.clock:
        raise GyroSimError('--rate, --loop, --loop-offset and --clock need --ros')
    if args.exact and not args.check:
        raise GyroSimError('--exact needs --check')
    out = args.out
    if out is not None and out.suffix not in ('.mcap', '.csv'):
        raise GyroSimError(f'--out {out}: unknown output format {out.suffix or "(none)"!r}; '
                           'use .mcap or .csv')
    if out is not None and out.resolve() == args.bag.resolve():
        raise GyroSimError(f'--out {out}: that is the bag being replayed')
    with Progress('replay') as progress:
        done = replay.replay(args.bag, _warn, out if out is not None and out.suffix == '.mcap'
                             else None, args.check, progress, f'gyro-sim replay {args.bag}')
    if out is not None and out.suffix == '.csv' and isinstance(done.processor, board.Board):
        write_csv(out, board_table(done.processor.collect(done.readings)), names=board_header(
            [part.name for part in done.processor.assembly.parts]))
    elif out is not None and out.suffix == '.csv':
        write_csv(out, reading_table(processor.as_readings(done.readings)))
    wall, duration = done.wall_s, done.duration_s
    factor = f'{duration / wall:.3g}' if wall > 0 else 'inf'
    rejected = sum(done.processor.rejected.values())
    print(f'replayed {args.bag}: {done.reader.message_count} messages read, {done.inputs} '
          f'inputs ({rejected} rejected), {len(done.readings)} outputs'
          + (f' -> {out}' if out is not None else ''))
    print(f'duration: {duration:.6g} s of inputs in {wall:.3g} s wall (real-time factor '
          f'{factor})')
    rtol = None if args.exact else args.rtol
    if args.check and not print_check(done.check, rtol, done.reader.complete):
        return 1
    return 0
