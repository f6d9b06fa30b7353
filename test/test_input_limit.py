"""
Input rates beyond what the model carries saturate there and flag, never overflow.

The node accepts rates up to ``rules.MAX_INPUT_RATE``; the models carry in-plane rates up to
:func:`gyro_sim.model.emulator.carried_rate` (twice the contact rate, within the slow flow's
regime). Beyond it every model runs at that rate, in the input's direction, and the reading
has the ``input limit`` fault (``docs/model.md`` section 10).
"""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from gyro_sim.model import slow
from gyro_sim.model.emulator import carried_rate, Emulator, FAULTS
from gyro_sim.resources import load_config
from gyro_sim.ros import rules

G = rules.STANDARD_GRAVITY
rates = st.floats(-rules.MAX_INPUT_RATE, rules.MAX_INPUT_RATE, allow_nan=False)
# the slow model overflowed after 0.1 s at 3000 rad/s; the fast models are costly per period
DURATION = {'slow': 0.3, 'cubic': 0.004, 'full': 0.004}
EXAMPLES = {'slow': 40, 'cubic': 8, 'full': 8}


@pytest.fixture(scope='module')
def config():
    return load_config('default')


def _run(config, model, w, duration, rate_hz=1000.0):
    t = np.arange(int(round(duration * rate_hz)) + 1) / rate_hz
    f = np.tile([0.0, 0.0, G], (len(t), 1))
    ws = np.tile(w, (len(t), 1))
    ws[0] = 0.0  # a step from rest
    return Emulator(config, model).run(t, ws, f)


def test_carried_rate_is_twice_the_contact_rate(config):
    """For the default part the contact rate binds (582 rad/s), not the slow flow's regime."""
    emulator = Emulator(config, 'slow')
    gain = max(abs(emulator.gains.g1), abs(emulator.gains.g2))
    contact = config.device.gap / config.device.radius / gain
    assert 500 < contact < 700
    assert emulator.carried_rate == pytest.approx(2 * contact, rel=1e-12)
    assert emulator.carried_rate < slow.SMALL_RATE * config.w_t
    assert carried_rate(config, emulator.gains) == emulator.carried_rate


def test_beyond_the_limit_the_model_carries_the_limit(config):
    """3000 and 1e4 rad/s about E1 give the same readings (the limit's), flagged; truth kept."""
    a = _run(config, 'slow', [3000.0, 0.0, 0.0], 0.2)
    b = _run(config, 'slow', [1e4, 0.0, 0.0], 0.2)
    np.testing.assert_array_equal(a.rate, b.rate)
    np.testing.assert_array_equal(a.tilt, b.tilt)
    assert all('input limit' in FAULTS[k] for k in a.faults[1:])
    assert any('contact' in FAULTS[k] for k in a.faults)  # twice the contact rate: rim down
    assert b.true_rate[-1, 0] == 1e4


@pytest.mark.parametrize('model', ['slow', 'cubic', 'full'])
def test_any_accepted_rate_gives_finite_outputs(config, model):
    """Every rate the node accepts, every model: finite readings, flagged beyond the limit."""
    limit = Emulator(config, 'slow').carried_rate

    @settings(max_examples=EXAMPLES[model], deadline=None)
    @given(rates, rates, rates)
    def check(w1, w2, w3):
        r = _run(config, model, [w1, w2, w3], DURATION[model])
        settled = slice(1, None)  # the fast models have no whole drive period at t = 0
        for name in ('rate', 'in_phase', 'quadrature', 'tilt'):
            assert np.isfinite(getattr(r, name)[settled]).all(), name
        limited = math.hypot(w1, w2) > limit
        assert all(('input limit' in FAULTS[k]) == limited for k in r.faults[settled])

    check()
