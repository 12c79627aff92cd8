"""Vehicle file loading: one test per class of bad input, each naming key and value."""

import math

import pytest
import yaml

from quad_emergency.core.vehicle import (VehicleFileError, default_vehicle_path, load_vehicle,
                                         vehicle_from_mapping)


def _data():
    with open(default_vehicle_path(), encoding='utf-8') as stream:
        return yaml.safe_load(stream)


def test_shipped_vehicle_is_the_papers():
    v = load_vehicle()
    assert v.mass == 0.5 and v.arm_length == 0.17
    assert v.inertia == (3.2e-3, 3.2e-3, 5.5e-3)
    assert v.bet_constant == pytest.approx(1.225 * 0.03 * 1.022)


def test_geometry_follows_conventions(vehicle):
    # R1 at +x, R2 at +y; R1's thrust axis is (0, -sin a, cos a) for a = +0.4.
    assert vehicle.rotor_pos_b[0].tolist() == [0.17, 0.0, 0.0]
    assert vehicle.rotor_pos_b[1].tolist() == [0.0, 0.17, 0.0]
    a = 0.4
    assert vehicle.thrust_axis_b[0] == pytest.approx([0.0, -math.sin(a), math.cos(a)])
    # R2 (tilt -0.4) leans towards -x: same yaw sense reversed for the other spin.
    assert vehicle.thrust_axis_b[1] == pytest.approx([-math.sin(a), 0.0, math.cos(a)])


@pytest.mark.parametrize('key', ['mass', 'rotor_spin', 'inertia'])
def test_missing_key(key):
    data = _data()
    del data[key]
    with pytest.raises(VehicleFileError, match=f'missing key.*{key}'):
        vehicle_from_mapping(data)


def test_unknown_key_is_a_typo():
    data = _data()
    data['masss'] = 0.5
    with pytest.raises(VehicleFileError, match='unknown key.*masss'):
        vehicle_from_mapping(data)


def test_wrong_type():
    data = _data()
    data['mass'] = 'heavy'
    with pytest.raises(VehicleFileError, match="mass: expected a number, got str 'heavy'"):
        vehicle_from_mapping(data)
    data = _data()
    data['inertia'] = [1e-3, 1e-3]
    with pytest.raises(VehicleFileError, match='inertia: expected 3 numbers'):
        vehicle_from_mapping(data)


def test_nan():
    data = _data()
    data['arm_length'] = float('nan')
    with pytest.raises(VehicleFileError, match='arm_length: must be finite, got nan'):
        vehicle_from_mapping(data)


@pytest.mark.parametrize('key,value,match', [
    ('mass', -0.5, r'mass: must be > 0, got -0.5'),
    ('inertia', [3.2e-3, -3.2e-3, 5.5e-3], r'inertia\[1\]: must be > 0, got -0.0032'),
    ('max_rotor_speed', 0.0, r'max_rotor_speed: must be > 0, got 0.0'),
])
def test_non_physical_value(key, value, match):
    data = _data()
    data[key] = value
    with pytest.raises(VehicleFileError, match=match):
        vehicle_from_mapping(data)


def test_spin_not_plus_minus_one():
    data = _data()
    data['rotor_spin'] = [-1, 2, -1, 1]
    with pytest.raises(VehicleFileError, match=r'rotor_spin: each entry must be -1 or 1'):
        vehicle_from_mapping(data)
    data['rotor_spin'] = [1, 1, 1, 1]
    with pytest.raises(VehicleFileError, match='two rotors must spin each way'):
        vehicle_from_mapping(data)


def test_inconsistent_yaw_drag():
    data = _data()
    data['rotational_drag'] = [0.0, 0.0, 1e-3]
    with pytest.raises(VehicleFileError, match='must equal yaw_drag'):
        vehicle_from_mapping(data)


def test_file_errors(tmp_path):
    with pytest.raises(VehicleFileError, match='no such file'):
        load_vehicle(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('mass: [1, 2\n')
    with pytest.raises(VehicleFileError, match='not valid YAML'):
        load_vehicle(bad)
    bad.write_text('- 1\n- 2\n')
    with pytest.raises(VehicleFileError, match='expected a mapping'):
        load_vehicle(bad)
    bad.write_text(yaml.safe_dump({**_data(), 'mass': -1.0}))
    with pytest.raises(VehicleFileError, match=f'{bad}: mass: must be > 0'):
        load_vehicle(bad)
