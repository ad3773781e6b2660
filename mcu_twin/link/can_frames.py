"""JSD -> JN CAN frames (SPEC.md 5.1): the table, and pack/unpack into preallocated buffers.

1 Mbit/s, standard 11-bit ids, 8 data bytes, every 10 ms, little-endian
(STM32 memory order).  ``FRAMES`` is the one definition: (id, layout,
field names) with layout ``"ff"`` (two float32), ``"slow"`` (0, TYPE, 0, 0,
float32 value), ``"q"`` (uint64) or ``"d"`` (float64).  0x152/0x153 are our
addition (SPEC 5.1 invites one): latitude/longitude as float64, because
float32 quantises them to ~0.3-0.5 m; the thesis' 0x14E stays as it was.  Units: acceleration [g], rate [deg/s],
magnetic field [mGauss], run time [ms].
"""
import struct

from mcu_twin import twofloat
from mcu_twin.compat import byte_view, const

try:                                    # a Cortex-M4F board: a value's bytes copied, not read (scale_thumb)
    from mcu_twin.dsp.scale_thumb import copy as _copy
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _copy = None

BITRATE = 1000000
PERIOD_MS = const(10)

ID_ACC_XY = const(0x14B)
ID_ACC_Z_GYR_X = const(0x14C)
ID_GYR_YZ = const(0x14D)
ID_SLOW = const(0x14E)
ID_TIME = const(0x14F)
ID_MAG_XY = const(0x150)
ID_MAG_ZZ = const(0x151)
ID_LAT_F64 = const(0x152)       # our addition: latitude [deg] as float64 (lossless), when new
ID_LON_F64 = const(0x153)       # our addition: longitude [deg] as float64, when new

FRAMES = (
    (ID_ACC_XY, "ff", ("acc_x_g", "acc_y_g")),
    (ID_ACC_Z_GYR_X, "ff", ("acc_z_g", "gyr_x_dps")),
    (ID_GYR_YZ, "ff", ("gyr_y_dps", "gyr_z_dps")),
    (ID_SLOW, "slow", ("type", "value")),
    (ID_TIME, "q", ("run_time_ms",)),
    (ID_MAG_XY, "ff", ("mag_x_mgauss", "mag_y_mgauss")),
    (ID_MAG_ZZ, "ff", ("mag_z_mgauss", "mag_z_mgauss")),   # mag Z repeated (thesis layout)
    (ID_LAT_F64, "d", ("lat_deg",)),
    (ID_LON_F64, "d", ("lon_deg",)),
)

# slow-data TYPE codes carried by 0x14E, only when new
SLOW_GPS_TIME = const(1)        # hhmmss.ss as a float
SLOW_LAT = const(2)             # [deg]
SLOW_LON = const(4)             # [deg]
SLOW_ALT = const(8)             # [m]
SLOW_SPEED = const(16)          # [m/s]
SLOW_COURSE = const(32)         # our addition: GPS course over ground [deg], 5 Hz when moving
SLOW_TEMP_X = const(121)        # accelerometer temperatures [degC], 1 Hz
SLOW_TEMP_Y = const(122)
SLOW_TEMP_Z = const(123)
SLOW_STATUS = const(124)        # our addition: sensor failures, bit mask as a float, 1 Hz
STATUS_ADC_X = const(1)         # bits of SLOW_STATUS
STATUS_ADC_Y = const(2)
STATUS_ADC_Z = const(4)
STATUS_MAG = const(8)
STATUS_GPS = const(16)
SLOW_TYPES = {SLOW_GPS_TIME: "gps_time_hhmmss", SLOW_LAT: "lat_deg", SLOW_LON: "lon_deg",
              SLOW_ALT: "alt_m", SLOW_SPEED: "speed_mps", SLOW_COURSE: "course_deg", SLOW_TEMP_X: "temp_x_c",
              SLOW_TEMP_Y: "temp_y_c", SLOW_TEMP_Z: "temp_z_c", SLOW_STATUS: "sensor_failures"}

LAYOUT = {}
for _id, _layout, _names in FRAMES:
    LAYOUT[_id] = _layout


def pack_ff(buf, a, b):
    """Two float32 into ``buf[0:8]``."""
    struct.pack_into("<ff", buf, 0, a, b)


def pack_slow(buf, type_code, value):
    """0, TYPE, 0, 0, float32 value into ``buf[0:8]``."""
    buf[0] = 0
    buf[1] = type_code
    buf[2] = 0
    buf[3] = 0
    struct.pack_into("<f", buf, 4, value)


def ff_view(arr, i):
    """Layout ``"ff"`` of ``arr[i]``, ``arr[i + 1]`` (a float32 array) as a view of the array's own
    bytes, made once: the frame is sent from where the values were computed, without packing (a
    float32 array's memory is the layout, little-endian; ``compat.byte_view``) -- on a board,
    reading a value to pack it would make a float object."""
    return byte_view(arr, 4 * i, 8)


def f32_view(arr, i):
    """The float32 ``arr[i]``'s four bytes as a view (``ff_view``)."""
    return byte_view(arr, 4 * i, 4)


def pack_slow_view(buf, type_code, value4):
    """``pack_slow`` with the value's float32 bytes ``value4`` (``f32_view``)."""
    buf[0] = 0
    buf[1] = type_code
    buf[2] = 0
    buf[3] = 0
    buf[4:8] = value4


def pack_time(buf, ms):
    """Run time [ms] as uint64 into ``buf[0:8]``."""
    struct.pack_into("<Q", buf, 0, ms)


def pack_f64(buf, value, lo=0.0):
    """One float64 into ``buf[0:8]``: ``value`` + ``lo`` (a two-float on a float32 board,
    ``mcu_twin.twofloat``)."""
    twofloat.pack_f64(buf, 0, value, lo)


def unpack(can_id, data, off=0):
    """Decode one frame (its 8 bytes at ``data[off:]``): (values tuple) by the table; None for an
    unknown id or short data."""
    layout = LAYOUT.get(can_id)
    if layout is None or len(data) < off + 8:
        return None
    if layout == "ff":
        return struct.unpack_from("<ff", data, off)
    if layout == "slow":
        return (data[off + 1], struct.unpack_from("<f", data, off + 4)[0])
    if layout == "d":
        return twofloat.unpack_f64(data, off)    # (hi, lo): lo is 0 where floats are double
    return struct.unpack_from("<Q", data, off)


# What a receive callback takes without making an object (issue 17: on a board every float read
# out of bytes is a heap object, and so is the tuple ``unpack`` returns): the values' bytes go
# into float32 storage where the main loop reads them, the rest of the frame whole into a slot.

def take_f(data, j, dst, i):
    """Layout "ff": float32 ``j`` (0, 1) of ``data`` into ``dst[i]`` (a float32 array): on a board
    its bytes copied, elsewhere the value as ``unpack`` decodes it (the same number)."""
    if _copy is not None:
        _copy(dst, i, data, j)
    else:
        dst[i] = struct.unpack_from("<f", data, 4 * j)[0]


def take_time(data):
    """Layout "q": the run time [ms] -- from its bytes while below 2**30 ms (12.4 days: a board's
    small integer, no object), beyond that as ``unpack`` decodes it."""
    if data[3] < 64 and not (data[4] | data[5] | data[6] | data[7]):
        return data[0] | data[1] << 8 | data[2] << 16 | data[3] << 24
    return struct.unpack_from("<Q", data, 0)[0]


def take_frame(data, dst, k):
    """The frame's 8 bytes into slot ``k`` of ``dst`` (a bytearray of 8-byte slots, 4-byte aligned:
    a board's heap block), for ``unpack(can_id, dst, 8 * k)`` later."""
    if _copy is not None:
        _copy(dst, 2 * k, data, 0)
        _copy(dst, 2 * k + 1, data, 1)
    else:
        dst[8 * k:8 * k + 8] = data[0:8]
