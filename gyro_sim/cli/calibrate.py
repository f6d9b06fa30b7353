"""
``gyro-sim calibrate``: the factory calibration of a configuration, and how far it holds.

It prints the derived numbers of the configuration, the calibrated complex gain per axis (the
full model's small-rate steady response, what the rate estimates divide by) beside the
leading-order closed form and the Floquet-matched slow flow, the part's errors per axis as a
test lab states them (scale factor, cross-axis sensitivity, raw and trimmed zero-rate bias,
quadrature, g-sensitivity from a tumble; ``../shared/MODEL.md`` section 8), and the
scale-factor nonlinearity table of the full model.
"""

import argparse
import cmath
import math

import numpy as np

from gyro_sim.cli.options import add_config_argument
from gyro_sim.model import electronics, imperfections, loops, slow
from gyro_sim.model.params import Config
from gyro_sim.resources import load_config

#: Axis labels: axis 1 senses the rate about E1 through beta, axis 2 about E2 through alpha.
AXES = ('1: Om1 -> beta', '2: Om2 -> alpha')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the options of ``gyro-sim calibrate``.

    :param parser: the subcommand's parser
    """
    add_config_argument(parser)


def _gain_cells(gain: complex, reference: complex | None) -> str:
    cells = f'  {abs(gain):>12.6g}{math.degrees(cmath.phase(gain)):>10.3f}'
    if reference is not None:
        cells += f'{abs(gain - reference) / abs(reference):>11.2e}'
    return cells


def gain_lines(config: Config) -> list[str]:
    """
    Tabulate the calibrated gains per axis beside the two slow-flow predictions.

    :param config: the configuration
    :returns: the lines: two of title, two header lines and one row per axis
    """
    full = electronics.calibrate(config)
    first = slow.steady_gains(slow.slow_flow(config, 'first'), config.w_t)
    floquet = slow.steady_gains(slow.slow_flow(config, 'floquet'), config.w_t)
    lines = [
        'calibrated gains: |G| in rad per rad/s, phase in deg against cos(wd t) (the drive',
        "velocity); rel. diff = |G - G_full| / |G_full|. The Floquet slow flow (the node's",
        'default) has its forcing matched to the full model, so it reads back by construction;',
        'the closed form shows what the leading order alone would give.',
        f'{"":<16}  {"full model (factory)":^22}  {"leading-order closed form":^33}'
        f'  {"Floquet slow flow":^33}'.rstrip(),
        f'{"axis":<16}' + f'  {"|G|":>12}{"phase":>10}'
        + f'  {"|G|":>12}{"phase":>10}{"rel. diff":>11}' * 2,
    ]
    for k, axis in enumerate(AXES):
        g = (full.g1, full.g2)[k]
        lines.append(f'{axis:<16}{_gain_cells(g, None)}{_gain_cells(first[k], g)}'
                     f'{_gain_cells(floquet[k], g)}')
    if config.electronics.sense.rebalanced:
        cal = loops.rebalance_calibration(config.reference())
        closed_forms = loops.command_rate(config.reference())
        lines += ['', 'force rebalance (the rate read from the in-phase command; these gains are',
                  'the open-loop part at the settled command v0): rate per unit command',
                  f'{"axis":<16}{"full model":>14}{"closed form":>14}{"rel. diff":>11}']
        for k, axis in enumerate(AXES):
            closed = closed_forms[k]
            lines.append(f'{axis:<16}{cal.scale[k]:>14.6g}{closed:>14.6g}'
                         f'{abs(cal.scale[k] - closed) / abs(cal.scale[k]):>11.2e}')
    return lines


#: deg/s per rad/s, and m/s^2 per g.
DEG = 180.0 / math.pi
G = electronics.STANDARD_GRAVITY


def error_lines(config: Config) -> list[str]:
    """
    Tabulate the part's errors per axis, measured and in closed form.

    Measured: the full model as a test lab measures a part; beside it the leading-order
    closed forms of :mod:`gyro_sim.model.imperfections`.

    :param config: the configuration
    :returns: the lines: a title, a header and one row per figure
    """
    readout = electronics.calibrate(config)
    sens = loops.sensitivity(config, readout)
    rest = loops.steady_reading(config, readout)
    trimmed, quadrature = rest.rates, rest.quadrature
    raw = trimmed + loops.trim(config, readout)
    gain = np.abs([readout.g1, readout.g2])
    tumble = electronics.tumble(config)
    closed = imperfections.closed_forms(config)
    cal = config.calibration
    none = (math.nan, math.nan)
    rows = [
        ('scale factor (reading / rate)', [sens[0, 0], sens[1, 1]],
         closed['scale factor (reading / rate)'], '{:.6f}'),
        ('cross-axis sensitivity (%)', [100 * sens[0, 1], 100 * sens[1, 0]],
         closed['cross-axis sensitivity (%)'], '{:.4f}'),
        ('zero-rate bias, raw (rad/s)', raw, closed['zero-rate bias, raw (rad/s)'], '{:.4e}'),
        ('  (deg/s)', raw * DEG, np.array(closed['zero-rate bias, raw (rad/s)']) * DEG,
         '{:.4f}'),
        ('zero-rate bias, trimmed (rad/s)' if cal.trim_bias else
         'zero-rate bias, not trimmed (rad/s)', trimmed, none, '{:.4e}'),
        ('quadrature at rest (rad)', quadrature, closed['quadrature (rad)'], '{:.4e}'),
        ('  rate-equivalent (rad/s)', quadrature / gain,
         closed['quadrature, rate-equivalent (rad/s)'], '{:.4f}'),
    ]
    bias_per_g = np.array(closed['bias g-sensitivity (rad/s per m/s^2)'])
    quadrature_per_g = np.array(closed['quadrature g-sensitivity (rad per m/s^2)'])
    for k, name in enumerate(('E1', 'E2', 'E3')):
        rows.append((f'bias g-sensitivity, g on {name} (deg/s per g)',
                     tumble.bias_per_g[:, k] * DEG * G, bias_per_g[:, k] * DEG * G, '{:.3e}'))
    for k, name in enumerate(('E1', 'E2', 'E3')):
        rows.append((f'quadrature g-sens., g on {name} (rad per m/s^2)',
                     tumble.quadrature_per_g[:, k], quadrature_per_g[:, k], '{:.3e}'))
    lines = [
        'errors per axis: the full model measured as a test lab would (factory calibration at',
        f'1 g on E3, trim {"on" if cal.trim_bias else "off"}, cross-axis compensation '
        f'{"on" if cal.cross_axis_compensation else "off"}; tumble: 1 g along +-E1, E2, E3),',
        'and the leading-order closed forms (docs/imperfections.md):',
        f'{"":<44}{"axis 1 (Om1)":>26}{"axis 2 (Om2)":>26}',
        f'{"":<44}' + f'{"model":>13}{"closed form":>13}' * 2,
    ]
    for name, measured, predicted, form in rows:
        cells = ''
        for m, p in zip(measured, predicted):
            cells += f'{form.format(float(m)):>13}'
            cells += f'{"-":>13}' if math.isnan(p) else f'{form.format(float(p)):>13}'
        lines.append(f'{name:<44}{cells}')
    return lines


def nonlinearity_lines(config: Config) -> list[str]:
    """
    Tabulate the full model's scale-factor nonlinearity, marking the rows that reach contact.

    :param config: the configuration
    :returns: the lines: a title, a header and one row per rate
    """
    lines = [
        'scale-factor nonlinearity (full model, steady state; tilt/contact = max tilt / (gap/R),',
        'CONTACT when >= 1):',
        f'{"rate (rad/s)":>12}{"reading_1/rate":>16}{"reading_2/rate":>16}'
        f'{"tilt/contact":>14}',
    ]
    for rate, reading_1, reading_2, tilt in electronics.nonlinearity_table(config):
        mark = '  CONTACT' if tilt >= 1.0 else ''
        lines.append(f'{rate:>12g}{reading_1:>16.6f}{reading_2:>16.6f}{tilt:>14.4f}{mark}')
    return lines


def run(args: argparse.Namespace) -> int:
    """
    Print the derived numbers, the gains and the nonlinearity table of the configuration.

    :param args: the parsed command line
    :returns: 0
    """
    config = load_config(args.config)
    print(f'config: {config.source}')
    summary = config.summary()
    width = max(len(name) for name in summary)
    for name, value in summary.items():
        print(f'  {name:<{width}}  {value:.6g}')
    print()
    for line in gain_lines(config):
        print(line)
    print()
    for line in error_lines(config):
        print(line)
    print()
    for line in nonlinearity_lines(config):
        print(line)
    return 0
