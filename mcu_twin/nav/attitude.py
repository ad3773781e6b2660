"""Attitude maths: Hamilton quaternions (w, x, y, z) for q_nb, DCMs, ZYX Euler angles [rad].

``quat_to_dcm(q)`` is C_nb (body -> NED); ``qmul(a, b)`` composes so that
C(a . b) = C(a) C(b): a body-frame rotation multiplies on the right, a
navigation-frame rotation on the left.
"""
import math


def qmul(a, b):
    return [a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]]


# qrot's series below |r| = 0.05 rad (a strapdown step's rotation): cos(a/2) and sin(a/2)/a to a^6,
# the next terms a^8/10321920 and a^8/185794560 below 4e-18 there -- a double's rounding, without
# a sine (a board's strapdown kernel, ``mechanisation_thumb``, evaluates the same polynomials)
QROT_SERIES_A2 = 0.0025
QC1 = 1.0 / 8.0
QC2 = 1.0 / 384.0
QC3 = 1.0 / 46080.0
QS0 = 0.5
QS1 = 1.0 / 48.0
QS2 = 1.0 / 3840.0
QS3 = 1.0 / 645120.0


def qrot(rx, ry, rz):
    """Quaternion of the rotation vector (rx, ry, rz) [rad]."""
    a2 = rx * rx + ry * ry + rz * rz
    if a2 < QROT_SERIES_A2:
        s = QS0 - a2 * (QS1 - a2 * (QS2 - a2 * QS3))
        return [1.0 - a2 * (QC1 - a2 * (QC2 - a2 * QC3)), rx * s, ry * s, rz * s]
    a = math.sqrt(a2)
    s = math.sin(0.5 * a) / a
    return [math.cos(0.5 * a), rx * s, ry * s, rz * s]


def qnormalize(q):
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return [q[0] / n, q[1] / n, q[2] / n, q[3] / n]


def quat_to_dcm(q):
    w, x, y, z = q
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def dcm_into(q, c):
    """``quat_to_dcm(q)`` into ``c`` (9, row-major): the same expressions, no tuples."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    c[0] = 1 - 2 * (y * y + z * z)
    c[1] = 2 * (x * y - w * z)
    c[2] = 2 * (x * z + w * y)
    c[3] = 2 * (x * y + w * z)
    c[4] = 1 - 2 * (x * x + z * z)
    c[5] = 2 * (y * z - w * x)
    c[6] = 2 * (x * z - w * y)
    c[7] = 2 * (y * z + w * x)
    c[8] = 1 - 2 * (x * x + y * y)


def quat_from_euler(roll, pitch, yaw):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]


def euler_from_dcm(c):
    """(roll, pitch, yaw) [rad] of C_nb; yaw in (-pi, pi]."""
    return (math.atan2(c[2][1], c[2][2]), -math.asin(max(-1.0, min(1.0, c[2][0]))), math.atan2(c[1][0], c[0][0]))


def euler_from_quat(q):
    """``euler_from_dcm(quat_to_dcm(q))`` from the five DCM entries it reads (the same expressions,
    so the same floats; the other four cost a board ~25 k instructions and ~400 B of float objects)."""
    w, x, y, z = q
    return euler_from_entries(2 * (y * z + w * x), 1 - 2 * (x * x + y * y), 2 * (x * z - w * y),
                              2 * (x * y + w * z), 1 - 2 * (y * y + z * z))


def euler_from_entries(c21, c22, c20, c10, c00):
    """(roll, pitch, yaw) [rad] from C_nb's entries c21, c22, c20, c10, c00 (``euler_from_dcm``)."""
    return math.atan2(c21, c22), -math.asin(max(-1.0, min(1.0, c20))), math.atan2(c10, c00)


def level(v, sr, cr, sp, cp):
    """The horizontal part of body vector ``v`` in the levelled frame (roll and pitch undone, the
    heading not applied), given sin/cos of roll (``sr``, ``cr``) and pitch (``sp``, ``cp``):
    (forward', right') = (v_x cp + (v_y sr + v_z cr) sp, v_y cr - v_z sr)."""
    return v[0] * cp + (v[1] * sr + v[2] * cr) * sp, v[1] * cr - v[2] * sr


def heading_of(v, roll, pitch):
    """Heading [rad] of the horizontal part of body vector ``v`` (a magnetic field: the magnetic
    heading; the Earth rate: true north), tilt-compensated with ``roll``, ``pitch`` [rad]."""
    n, e = level(v, math.sin(roll), math.cos(roll), math.sin(pitch), math.cos(pitch))
    return math.atan2(-e, n)
