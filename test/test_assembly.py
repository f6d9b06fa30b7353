"""
The assembly file and its geometry (gyro_sim.model.assembly): validation, frames, readings.

No ROS here: the model layer's assembly is plain numpy.
"""

import copy
import math

import numpy as np
import pytest
import yaml

from gyro_sim import resources
from gyro_sim.errors import ConfigError
from gyro_sim.model.assembly import assembly_from_dict, MAX_AXIS_ANGLE
from gyro_sim.model.rotation import matrix_rpy, rpy_matrix


def _board3() -> dict:
    return yaml.safe_load((resources.config_dir() / 'board3.yaml').read_text())


def _load(data: dict):
    return assembly_from_dict(data, 'test', resources.load_config)


def test_the_shipped_board_reads_x_y_z_along_the_board_axes():
    assembly = resources.load_device('board3')
    np.testing.assert_allclose(assembly.sensing_matrix(), np.eye(3), atol=1e-15)
    assert [p.config.noise.seed for p in assembly.parts] == [2901, 2902]
    assert [assembly.channel_name(k) for k in range(3)] == ['xy.rate_1', 'xy.rate_2',
                                                             'z.rate_1']


def test_a_part_config_path_is_relative_to_the_assembly_file(tmp_path):
    data = _board3()
    (tmp_path / 'parts').mkdir()
    (tmp_path / 'parts' / 'mine.yaml').write_text(
        (resources.config_dir() / 'fabricated.yaml').read_text())
    data['assembly']['parts'][1]['config'] = 'parts/mine.yaml'
    path = tmp_path / 'board.yaml'
    path.write_text(yaml.safe_dump(data))
    assembly = resources.load_device(path)
    assert assembly.parts[1].config.source == str(tmp_path / 'parts' / 'mine.yaml')
    assert assembly.parts[0].config.source.endswith('adxrs290.yaml')


@pytest.mark.parametrize('edit, key, reason', [
    (lambda a: a['parts'][0].pop('seed'), 'assembly.parts[0].seed', 'missing'),
    (lambda a: a['parts'][1].update(name='z/axis'), 'assembly.parts[1].name', 'ROS name'),
    (lambda a: a['parts'][1].update(name='xy'), 'assembly.parts[1].name', 'another part'),
    (lambda a: a['parts'][0].update(seed=-1), 'assembly.parts[0].seed', '[0, 2^63)'),
    (lambda a: a['parts'][0].update(config='nonesuch'), 'assembly.parts[0].config',
     'cannot read'),
    (lambda a: a['parts'][0].update(mounting_rpy=[0, 0]), 'assembly.parts[0].mounting_rpy',
     '3 finite numbers'),
    (lambda a: a['parts'][0].update(position=[2.0, 0, 0]), 'assembly.parts[0].position',
     'within 1.0 m'),
    (lambda a: a['parts'][0].update(colour='red'), 'assembly.parts[0].colour', 'unknown key'),
    (lambda a: a.update(misalignment_rpy=[0.1, 0, 0]), 'assembly.misalignment_rpy',
     'at most 0.05'),
    (lambda a: a['axes'].pop('z'), 'assembly.axes', 'x, y and z'),
    (lambda a: a['axes'].update(z='q.rate_1'), 'assembly.axes.z', '<part>.<channel>'),
    (lambda a: a['axes'].update(z='xy.rate_1'), 'assembly.axes.z', 'another board axis'),
    (lambda a: a['axes'].update(z='z.rate_2'), 'assembly.axes.z',
     'senses (0, 1, 0) in the board frame, 90 deg from +z'),
    (lambda a: a['parts'][1].update(mounting_rpy=[0.0, math.pi / 2, 0.0]), 'assembly.axes.z',
     'senses (0, 0, -1)'),
])
def test_a_bad_assembly_is_one_error_naming_the_key_and_the_reason(edit, key, reason):
    data = _board3()
    edit(data['assembly'])
    with pytest.raises(ConfigError) as error:
        _load(data)
    assert str(error.value).startswith(key + ':'), error.value
    assert reason in str(error.value)


def test_a_top_level_key_besides_assembly_is_refused():
    data = _board3()
    data['device'] = {}
    with pytest.raises(ConfigError, match='^device: unknown section'):
        _load(data)


def test_a_channel_within_the_axis_tolerance_is_accepted_and_read_as_mounted():
    data = _board3()
    tilt = 0.8 * MAX_AXIS_ANGLE
    data['assembly']['parts'][1]['mounting_rpy'] = [0.0, -math.pi / 2 + tilt, 0.0]
    assembly = _load(data)
    assert math.isclose(math.acos(assembly.direction(2)[2]), tilt, rel_tol=1e-9)
    data['assembly']['parts'][1]['mounting_rpy'] = [0.0, -math.pi / 2 + 1.3 * MAX_AXIS_ANGLE,
                                                    0.0]
    with pytest.raises(ConfigError, match='^assembly.axes.z: z.rate_1 senses'):
        _load(data)


def test_the_misalignment_turns_every_channel_direction():
    data = _board3()
    data['assembly']['misalignment_rpy'] = [0.01, -0.02, 0.03]
    assembly = _load(data)
    m = rpy_matrix(0.01, -0.02, 0.03)
    np.testing.assert_allclose(assembly.sensing_matrix(), m.T, atol=1e-15)  # rows: M e_i


def test_matrix_rpy_inverts_rpy_matrix_also_at_gimbal_lock():
    for rpy in [(0.3, -0.2, 1.1), (-2.0, 1.2, -3.0), (0.0, -math.pi / 2, 0.4),
                (0.7, math.pi / 2, 0.0)]:
        r = rpy_matrix(*rpy)
        np.testing.assert_allclose(rpy_matrix(*matrix_rpy(r)), r, atol=1e-15)


def test_a_part_mounting_composes_the_board_the_misalignment_and_the_part():
    data = _board3()
    data['assembly']['misalignment_rpy'] = [0.01, 0.0, -0.02]
    assembly = _load(data)
    board_rpy, board_lever = (0.2, -0.1, 0.5), (0.1, 0.0, -0.05)
    rpy, lever = assembly.mounting(1, board_rpy, board_lever)
    expected = rpy_matrix(*board_rpy) @ rpy_matrix(0.01, 0.0, -0.02) @ rpy_matrix(
        0.0, -math.pi / 2, 0.0)
    np.testing.assert_allclose(rpy_matrix(*rpy), expected, atol=1e-15)
    np.testing.assert_allclose(lever, np.array(board_lever)
                               + rpy_matrix(*board_rpy) @ np.array([0.01, 0.0, 0.0]),
                               atol=1e-17)


def test_the_board_reads_its_channels_and_their_variances_on_the_diagonal():
    assembly = resources.load_device('board3')
    xy = np.array([[1.0, 2.0], [3.0, 4.0]])
    z = np.array([[5.0, 6.0], [7.0, 8.0]])
    np.testing.assert_array_equal(assembly.board_rates([xy, z]), [[1, 2, 5], [3, 4, 7]])
    covariance = assembly.board_covariance([xy, z]).reshape(2, 3, 3)
    np.testing.assert_array_equal(covariance[0], np.diag([1.0, 2.0, 5.0]))
    np.testing.assert_array_equal(covariance[1], np.diag([3.0, 4.0, 7.0]))


def test_an_assembly_round_trips_through_its_dict_with_the_configs_inline():
    assembly = resources.load_device('board3')
    again = assembly_from_dict(copy.deepcopy(assembly.to_dict()), 'again')
    assert [p.config.to_dict() for p in again.parts] == [p.config.to_dict()
                                                         for p in assembly.parts]
    assert [(p.name, p.seed, p.mounting_rpy, p.position) for p in again.parts] == [
        (p.name, p.seed, p.mounting_rpy, p.position) for p in assembly.parts]
    assert again.axes == assembly.axes
    assert again.misalignment_rpy == assembly.misalignment_rpy
