"""Issue 12: the information wall -- the firmware knows its ports' bytes and its unit configuration,
nothing of the simulated world -- and the realistic world draws each unit's own errors."""
import json
import os

import numpy as np
import pytest

from hil.rigs import system
from hil.world import scenarios
from hil.world.world import World
from mcu_twin import config
from mcu_twin.units import jn as jn_module

ROOT = os.path.join(os.path.dirname(__file__), "..")


def _captured_unit_args(monkeypatch, scenario, seed):
    seen = []
    real = jn_module.Jn.__init__

    def spy(self, ports, cfg, **kw):
        seen.append((cfg, kw))
        real(self, ports, cfg, **kw)
    monkeypatch.setattr(jn_module.Jn, "__init__", spy)
    rig = system.SystemRig(scenario, seed, jn_kwargs={"layout": "extended"})
    rig.close()
    return seen[0]


def test_nothing_of_the_scenario_reaches_the_navigation_unit(monkeypatch):
    """Two worlds that differ in everything the old code handed over (declination, GPS errors and
    latency, magnetometer) and in the seed: the unit is built with the same arguments, its
    configuration is the shipped file, and its filter's parameters are the same numbers."""
    a = scenarios.get("drive")
    b = scenarios.get("ideal")
    b.override("mag.declination_deg", 12.0)
    b.override("gps.latency_s", 0.01)
    b.override("gps.sigma_h_fast_m", 9.0)
    cfg_a, kw_a = _captured_unit_args(monkeypatch, a, 1)
    cfg_b, kw_b = _captured_unit_args(monkeypatch, b, 7)
    assert kw_a == kw_b == {"layout": "extended", "power_up_us": 0}
    assert cfg_a == cfg_b == system.load_unit_config(os.path.join(ROOT, "config", "unit.json"))
    from mcu_twin.nav.ekf import EkfParams
    pa, pb = vars(EkfParams(cfg_a)), vars(EkfParams(cfg_b))
    assert pa == pb


def test_the_units_declination_is_a_magnetic_model_and_the_world_uses_another():
    """The configuration's declination is WMM2015 at the site (pygeomag); the world's field is
    IGRF-14 plus a drawn anomaly, so the two differ as in life."""
    from pygeomag import GeoMag
    cfg = system.load_unit_config(os.path.join(ROOT, "config", "unit.json"))
    sc = scenarios.get("drive")
    wmm = GeoMag(coefficients_file="wmm/WMM_2015.COF").calculate(glat=sc.lat0_deg, glon=sc.lon0_deg,
                                                                  alt=sc.h0_m / 1000.0, time=2015.38)
    assert abs(cfg.get("site", "declination_deg") - wmm.d) < 0.005
    w = World(sc, seed=1)
    m = w.mag_model.m_n
    dec_world = np.degrees(np.arctan2(m[1], m[0]))
    assert 0.01 < abs(dec_world - cfg.get("site", "declination_deg")) < 1.0, dec_world


def test_a_configuration_with_an_unknown_key_is_refused():
    with pytest.raises(ValueError, match="unknown key"):
        config.UnitConfig({"gps": {"cep": 2.5}})
    with pytest.raises(ValueError, match="unknown section"):
        config.UnitConfig({"scenario": {}})
    c = config.UnitConfig(json.load(open(os.path.join(ROOT, "config", "unit.json"))))
    assert c.get("install", "gps_antenna_m") == [0.5, -0.1, -1.0]


def test_each_seed_is_another_unit():
    """The realistic world draws the unit's calibration residuals per seed; the ideal one applies
    the firmware's calibration exactly."""
    rows = [World(scenarios.get("drive"), seed=s).gyros[2].row for s in (1, 2)]
    ideal = World(scenarios.get("ideal"), seed=1).gyros[2].row
    assert not np.allclose(rows[0], rows[1], rtol=1e-6, atol=0)
    M = np.linalg.inv(__import__("hil.world.sensors", fromlist=["x"]).sem_ts(scenarios.get("ideal").gyro.sem))
    assert np.allclose(ideal, M[2], rtol=0, atol=0)
    res = [World(scenarios.get("drive"), seed=s).adcs[1].thermal_residual for s in (1, 2)]
    assert res[0] != res[1] and all(abs(r) < 5 * 6.4e-4 * 3 ** 0.5 for r in res)


def test_the_error_budget_runs_turn_one_source_on():
    s = scenarios.drive_with(["mag"])
    assert s.gps.antenna_lever_arm_m == scenarios.get("drive").gps.antenna_lever_arm_m     # the installation
    assert s.mag.hard_iron_residual_mgauss == 1.5 and s.mag.igrf
    assert s.gps.outages == () and s.vehicle.vibration == () and s.gyro.sf_residual_ppm == 0.0
    full = scenarios.drive_with(list(scenarios.ERROR_SOURCES))
    assert full.metadata_json().replace(full.name, "drive") == scenarios.get("drive").metadata_json()


def test_unit_config_command_writes_the_wmm_declination(tmp_path, capsys):
    from tools import cli
    out = tmp_path / "u.json"
    assert cli.main(["unit-config", "--lat", "50.087", "--lon", "14.421", "--alt", "300", "--date", "2015-05-20",
                     "--out", str(out)]) == 0
    c = system.load_unit_config(str(out))
    assert abs(c.get("site", "declination_deg") - 3.5782) < 1e-4
    assert c.get("install", "gps_antenna_m") == [0.5, -0.1, -1.0]          # the rest as the base file
    for args in (["--date", "2015-13-01"], ["--date", "2040-01-01"], ["--lat", "95"]):
        base = {"--lat": "50", "--lon": "14", "--date": "2015-05-20"}
        base.update(dict(zip(args[::2], args[1::2])))
        argv = ["unit-config", "--out", str(out)] + [x for kv in base.items() for x in kv]
        assert cli.main(argv) == 2
    bad = tmp_path / "bad.json"
    bad.write_text('{"gps": {"cep": 1}}')
    assert cli.main(["demo", "--unit-config", str(bad), "--duration", "1", "--out", str(tmp_path / "d"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("tgins: error: --unit-config") and "unknown key" in err[-1]
