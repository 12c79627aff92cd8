"""CLI contract of ``hover``, ``hover-table`` and ``design-sweep`` (keys other checks use)."""

import csv
import json

import pytest

from quad_emergency.cli import main

HOVER_KEYS = {'feasible', 'reason', 'failed_rotors', 'rho', 'tilt', 'n', 'omega_body',
              'rotor_speeds', 'thrusts', 'tau_p', 'power', 'residual_max'}


def _json(capsys, argv):
    code = main(argv)
    return code, json.loads(capsys.readouterr().out)


def test_hover_json_contract(capsys):
    code, out = _json(capsys, ['hover', '--failed-rotor', '4', '--rho', '0', '--tilt', '0.4',
                               '--json'])
    assert code == 0 and set(out) == HOVER_KEYS
    assert out['power'] == pytest.approx(44.929, abs=1e-3)
    assert out['tilt'] == [0.4, -0.4, 0.4, -0.4] and out['failed_rotors'] == [4]
    assert len(out['tau_p']) == 4 and len(out['tau_p'][0]) == 3


def test_hover_best_rho_and_infeasible(capsys):
    code, out = _json(capsys, ['hover', '--best-rho', '--json'])
    assert code == 0 and out['feasible'] and out['rho'] > 0
    code, out = _json(capsys, ['hover', '--failed-rotor', '1', '2', '--json'])
    assert code == 1 and not out['feasible'] and 'adjacent' in out['reason']
    assert out['power'] is None                      # NaN becomes null, not invalid JSON


def test_hover_bad_vehicle_file_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / 'v.yaml'
    bad.write_text('mass: 1\n')
    assert main(['hover', '--vehicle', str(bad)]) == 2
    assert 'missing key' in capsys.readouterr().err


def test_hover_table_lists_the_three_paper_cases(capsys):
    code, rows = _json(capsys, ['hover-table', '--json'])
    assert code == 0 and [r['paper_power'] for r in rows] == [44.9, 46.25, 54.0]
    assert abs(rows[0]['diff_percent']) < 0.5 and abs(rows[1]['diff_percent']) < 0.5


def test_design_sweep_writes_png_and_csv(tmp_path, capsys):
    assert main(['design-sweep', '--out', str(tmp_path), '--tilts', '0', '0.4',
                 '--rho-points', '9']) == 0
    assert (tmp_path / 'design_sweep.png').stat().st_size > 10000
    with open(tmp_path / 'design_sweep.csv', encoding='utf-8') as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 18
    first = [r for r in rows if r['tilt'] == '0.4' and r['rho'] == '0'][0]
    assert float(first['power']) == pytest.approx(44.929, abs=1e-3)
