"""WGS-84 Earth model in double precision: radii, normal gravity, rates, LLA<->ECEF<->NED.

All angles in [rad] unless a name says ``_deg``; heights are ellipsoidal [m].
"""
import math
import struct

A = 6378137.0                      # semi-major axis [m]
F = 1.0 / 298.257223563            # flattening
B = A * (1.0 - F)                  # semi-minor axis [m]
E2 = F * (2.0 - F)                 # first eccentricity squared
OMEGA_E = 7.292115e-5              # Earth rotation rate [rad/s]
GM = 3.986004418e14                # [m^3/s^2]
G0 = 9.80665                       # standard gravity [m/s^2] (unit conversions)
GAMMA_E = 9.7803253359             # normal gravity at the equator [m/s^2]
K_SOMIGLIANA = 0.00193185265241
M_RATIO = OMEGA_E * OMEGA_E * A * A * B / GM
# ``earth_thumb.terms``' constants as float32 words, each the correctly rounded double (a board's
# decimal parse is an ulp off): pi/4, pi/2 and its rest, Cephes' sinf (z^1..z^3) and cosf (z^1..z^3)
# coefficients, 1/2, 1, A, E2, 1 - E2, OMEGA_E, GAMMA_E, K_SOMIGLIANA, gravity's height terms
# 2 / A (1 + F + M_RATIO), 2 / A 2 F and 3 / A^2, and 2 (tests/test_earth.py)
THUMB_K = struct.unpack("<21f", bytes.fromhex(
    "db0f493fdb0fc93f2ebd3bb3a3aa2abe9e83083cf9a14cb9a5aa2a3d1a06b6bacef5cc370000003f0000803f32a5c24a"
    "885cdb3b47497e3f3fed9838367c1c413836fd3a117ea934e87e1031320fa62900000040"))


def radii(lat):
    """(R_M meridian, R_N prime vertical) radii of curvature [m] at ``lat``."""
    return _radii_of_sin(math.sin(lat))


def _radii_of_sin(s):
    w = 1.0 - E2 * s * s
    rn = A / math.sqrt(w)
    return rn * (1.0 - E2) / w, rn


def gravity(lat, h):
    """WGS-84 normal gravity magnitude [m/s^2] (Somigliana + height terms); points down."""
    return _gravity_of_sin2(math.sin(lat) ** 2, h)


def _gravity_of_sin2(s2, h):
    g = GAMMA_E * (1.0 + K_SOMIGLIANA * s2) / math.sqrt(1.0 - E2 * s2)
    return g * (1.0 - 2.0 / A * (1.0 + F + M_RATIO - 2.0 * F * s2) * h + 3.0 * h * h / (A * A))


def earth_rate_n(lat, omega=OMEGA_E):
    """Earth rate resolved in NED [rad/s] (``omega``: the rate in another unit, e.g. [deg/s])."""
    return _earth_rate(math.sin(lat), math.cos(lat), omega)


def _earth_rate(s, c, omega):
    return (omega * c, 0.0, -omega * s)


def transport_rate_n(lat, h, vn, ve):
    """Rate of the NED frame relative to the Earth, resolved in NED [rad/s]."""
    rm, rn = radii(lat)
    return _transport(math.sin(lat), math.cos(lat), rm, rn, h, vn, ve)


def _transport(s, c, rm, rn, h, vn, ve):
    return (ve / (rn + h), -vn / (rm + h), -ve * s / c / (rn + h))


def step_terms(lat, h, vn, ve):
    """What a strapdown step needs of the Earth at (``lat``, ``h``) moving at (``vn``, ``ve``) [m/s]:
    (R_M, R_N, cos(lat), w_ie, w_en, g) -- the values of ``radii``, ``earth_rate_n``,
    ``transport_rate_n`` and ``gravity`` (their own expressions), with each sine, cosine and
    radius once (they were taken five, three and two times a step)."""
    s = math.sin(lat)
    c = math.cos(lat)
    rm, rn = _radii_of_sin(s)
    return (rm, rn, c, _earth_rate(s, c, OMEGA_E), _transport(s, c, rm, rn, h, vn, ve),
            _gravity_of_sin2(s ** 2, h))


def lla_to_ecef(lat, lon, h):
    """Geodetic -> ECEF [m]."""
    _, rn = radii(lat)
    cl = math.cos(lat)
    return ((rn + h) * cl * math.cos(lon), (rn + h) * cl * math.sin(lon),
            (rn * (1.0 - E2) + h) * math.sin(lat))


def ecef_to_lla(x, y, z):
    """ECEF [m] -> geodetic (lat, lon [rad], h [m]); iterative, converges to < 1e-12 rad."""
    lon = math.atan2(y, x)
    p = math.sqrt(x * x + y * y)
    lat = math.atan2(z, p * (1.0 - E2))
    h = 0.0
    for _ in range(10):
        _, rn = radii(lat)
        h = p / math.cos(lat) - rn if abs(lat) < 1.4 else z / math.sin(lat) - rn * (1.0 - E2)
        lat_new = math.atan2(z, p * (1.0 - E2 * rn / (rn + h)))
        if abs(lat_new - lat) < 1e-14:
            lat = lat_new
            break
        lat = lat_new
    return lat, lon, h


def lla_to_ned(lat, lon, h, lat0, lon0, h0):
    """Position (lat, lon, h) as NED [m] relative to the origin (lat0, lon0, h0)."""
    x, y, z = lla_to_ecef(lat, lon, h)
    x0, y0, z0 = lla_to_ecef(lat0, lon0, h0)
    dx, dy, dz = x - x0, y - y0, z - z0
    sl, cl = math.sin(lat0), math.cos(lat0)
    so, co = math.sin(lon0), math.cos(lon0)
    n = -sl * co * dx - sl * so * dy + cl * dz
    e = -so * dx + co * dy
    d = -cl * co * dx - cl * so * dy - sl * dz
    return n, e, d


def ned_to_lla(n, e, d, lat0, lon0, h0):
    """NED [m] relative to the origin -> (lat, lon [rad], h [m])."""
    sl, cl = math.sin(lat0), math.cos(lat0)
    so, co = math.sin(lon0), math.cos(lon0)
    dx = -sl * co * n - so * e - cl * co * d
    dy = -sl * so * n + co * e - cl * so * d
    dz = cl * n - sl * d
    x0, y0, z0 = lla_to_ecef(lat0, lon0, h0)
    return ecef_to_lla(x0 + dx, y0 + dy, z0 + dz)
