"""
The slow model's steps of whole drive periods by force rebalance.

docs/loops.md "The slow model's periods": the period maps are their integrals, the
exponential and the chain's batch of steps are what one step at a time gives, and the
8-period step follows the one-period step.
"""

from dataclasses import replace
import math

import numpy as np
from scipy.integrate import quad_vec
from scipy.linalg import expm

from gyro_sim.model import emulator, loops, mat4, readout_chain, slow
from gyro_sim.model.emulator import Emulator, PART
from gyro_sim.model.params import Noise, ReadoutChain
from gyro_sim.resources import load_config


def test_period_maps_are_their_integrals():
    config = load_config('rebalanced')
    l0 = slow.slow_flow(config).l0
    g = np.arange(16.0).reshape(4, 4) * 1e-3
    period = 2 * math.pi
    e, p, psi = loops.period_maps(l0, g, period)
    np.testing.assert_allclose(e, expm(l0 * period), rtol=0, atol=1e-14)
    for k in range(3):
        want, _ = quad_vec(lambda r, k=k: expm(l0 * (period - r)) * r**k, 0.0, period,
                           epsabs=1e-14)
        np.testing.assert_allclose(psi[k], want, rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(p, psi[0] @ g, rtol=1e-14, atol=1e-18)


def test_expm_ends_its_series_at_scipys_exponential():
    rng = np.random.default_rng(7)
    for scale in (1e-4, 1e-2, 0.2, 3.0, 40.0):
        for size in (4, 6):
            a = rng.standard_normal((size, size)) * scale / size
            out, term, tmp = np.empty((size, size)), np.empty((size, size)), np.empty((size, size))
            mat4.expm(a, 1.0, out, term, tmp)
            want = expm(a)
            assert np.abs(out - want).max() <= 4e-15 * np.abs(want).max() * max(1.0, scale)


def test_expm_series_is_scipys_exponential_up_to_the_largest_factor():
    config = load_config('rebalanced')
    l0 = slow.slow_flow(config).l0
    period = 2 * math.pi
    for largest, squares in ((4 * period, 0), (40 * period, 4)):
        powers, terms, squarings = mat4.powers(l0, largest)
        assert squarings == squares and terms < mat4.SERIES_TERMS
        out, tmp = np.empty((4, 4)), np.empty((4, 4))
        for factor in (1e-3, 0.37 * period, largest):
            mat4.expm_series(powers, terms, squarings, factor, out, tmp)
            want = expm(l0 * factor)
            assert np.abs(out - want).max() <= 4e-15 * np.abs(want).max()


def test_a_piece_is_the_linear_flow_with_its_polynomial_forcing():
    config = load_config('rebalanced')
    l0 = slow.slow_flow(config).l0
    rng = np.random.default_rng(5)
    s0, g, c1, c2 = (rng.standard_normal(4) * scale for scale in (1e-4, 1e-6, 1e-7, 1e-8))
    for h in (1e-9, 0.4, 2 * math.pi):
        s = np.concatenate([s0, [0.0, 0.0]])
        loops.piece_step(s, h, l0, g, c1, c2, np.empty((2, 4)))
        forced, _ = quad_vec(lambda r, h=h: expm(l0 * (h - r)) @ (g + c1 * r + c2 * r * r), 0.0, h,
                             epsabs=1e-20)
        want = expm(l0 * h) @ s0 + forced
        np.testing.assert_allclose(s[:4], want, rtol=0, atol=1e-13 * np.abs(want).max())
        assert s[4] == s[5] == 0.0  # the bounce is not its business


def test_the_chains_batch_is_its_steps_one_by_one():
    config = load_config('rebalanced')  # a 2-pole filter, white noise through it
    chain = readout_chain.new_chain(config, np.eye(6) * 1e-6)
    one = readout_chain.Chain(chain.order, chain.buf.copy())
    rows = np.random.default_rng(3).standard_normal((5, 6))
    outs = []
    for i, row in enumerate(rows):
        readout_chain.step(row.copy(), 1e-4, 11, 2, i, True, one.views, np.empty(64))
        outs.append(one.views.out.copy())
    readout_chain.steps(rows.ravel().copy(), 5, 1e-4, 11, 2, 0, True, chain.views,
                        np.empty(64))
    np.testing.assert_array_equal(chain.buf, one.buf)
    assert np.any(outs[-1] != outs[0])


def _step_response(block: int | None) -> np.ndarray:
    """Return the quiet rebalanced part's rates on a 0.3 rad/s step about E1 (1 kHz inputs)."""
    config = replace(load_config('rebalanced'), noise=Noise(), readout=ReadoutChain())  # no LSB
    emu = Emulator(config, 'slow')
    if block is not None:  # the step's length in whole periods, as the model would take it
        emu._packed[PART.fr_block.start] = block
    t = np.arange(200) / 1000.0
    w = np.zeros((len(t), 3))
    w[t >= 0.05, 0] = 0.3
    f = np.tile((0.0, 0.0, 9.80665), (len(t), 1))
    return emu.run(t, w, f).rate[:, 0]


def test_the_step_of_whole_periods_follows_one_period_steps():
    eight, one = _step_response(None), _step_response(1)
    assert emulator.FR_BLOCK == 8
    # measured 1.9e-8 rad/s: the fit over 8 periods follows the fit over one to 6e-8
    assert np.abs(eight - one).max() < 1e-6 * 0.3
    assert abs(eight[-1] - 0.3) < 1e-3 * 0.3  # settled on the step
