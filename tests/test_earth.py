import math

import numpy as np
import pymap3d

from hil.world import trajectory
from mcu_twin.nav import earth


def test_lla_ned_against_pymap3d():
    lat0, lon0, h0 = math.radians(50.087), math.radians(14.421), 300.0
    for lat, lon, h in [(50.1, 14.5, 350.0), (50.0, 14.3, 250.0), (50.087, 14.421, 300.0)]:
        ned = earth.lla_to_ned(math.radians(lat), math.radians(lon), h, lat0, lon0, h0)
        ref = pymap3d.geodetic2ned(lat, lon, h, 50.087, 14.421, 300.0)
        assert np.allclose(ned, ref, atol=1e-6)
        back = earth.ned_to_lla(*ned, lat0, lon0, h0)
        assert abs(math.degrees(back[0]) - lat) < 1e-11 and abs(math.degrees(back[1]) - lon) < 1e-11
        assert abs(back[2] - h) < 1e-6


def test_gravity_and_radii():
    # Somigliana at equator and pole: the WGS-84 defining normal gravity values
    assert abs(earth.gravity(0.0, 0.0) - 9.7803253359) < 1e-9
    assert abs(earth.gravity(math.pi / 2, 0.0) - 9.8321849378) < 1e-8
    assert earth.gravity(0.87, 1000.0) < earth.gravity(0.87, 0.0) - 3e-3    # free-air gradient ~3.1e-6 /m
    lat = np.array([0.2, 0.87])
    assert np.allclose(trajectory.gravity_np(lat, np.array([10.0, 500.0])),
                       [earth.gravity(0.2, 10.0), earth.gravity(0.87, 500.0)], rtol=0, atol=1e-12)
    rm, rn = trajectory.radii_np(lat)
    assert np.allclose(rm, [earth.radii(x)[0] for x in lat]) and np.allclose(rn, [earth.radii(x)[1] for x in lat])


def test_a_steps_earth_terms_are_the_separate_functions_values_bit_for_bit():
    """``step_terms`` (the strapdown's one call) gives exactly ``radii``, ``cos``, ``earth_rate_n``,
    ``transport_rate_n`` and ``gravity``; ``attitude.euler_from_quat`` exactly the DCM's angles --
    the firmware's output bytes rest on it (tests/test_same_bytes.py)."""
    from mcu_twin.nav import attitude
    rng = np.random.default_rng(5)
    for _ in range(2000):
        lat, h = float(rng.uniform(-1.5, 1.5)), float(rng.uniform(-400, 9000))
        vn, ve = (float(x) for x in rng.normal(0, 30, 2))
        assert earth.step_terms(lat, h, vn, ve) == (*earth.radii(lat), math.cos(lat), earth.earth_rate_n(lat),
                                                    earth.transport_rate_n(lat, h, vn, ve), earth.gravity(lat, h))
        q = attitude.qnormalize([float(x) for x in rng.normal(0, 1, 4)])
        assert attitude.euler_from_quat(q) == attitude.euler_from_dcm(attitude.quat_to_dcm(q))
