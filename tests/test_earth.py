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


def test_the_board_kernels_constants_are_the_correctly_rounded_float32_of_their_values():
    """``earth.THUMB_K`` (``earth_thumb.terms``' float32 words, from hex: a board's decimal parse is
    an ulp off) against the double values they stand for, each rounded to float32 here."""
    import math
    import struct
    from mcu_twin.nav import earth as e
    f32 = lambda x: struct.unpack("<f", struct.pack("<f", x))[0]      # noqa: E731
    pi2 = f32(math.pi / 2)
    want = (math.pi / 4, pi2, math.pi / 2 - pi2, -1.6666654611e-1, 8.3321608736e-3, -1.9515295891e-4,
            4.166664568298827e-2, -1.388731625493765e-3, 2.443315711809948e-5, 0.5, 1.0, e.A, e.E2, 1.0 - e.E2,
            e.OMEGA_E, e.GAMMA_E, e.K_SOMIGLIANA, 2.0 / e.A * (1.0 + e.F + e.M_RATIO), 2.0 / e.A * 2.0 * e.F,
            3.0 / (e.A * e.A), 2.0)
    assert e.THUMB_K == tuple(f32(x) for x in want)

