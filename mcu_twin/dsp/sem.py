"""Sensor error model (SEM) for accelerometers and gyros (SPEC.md 4.2).

u = T S (y - b), T = [[1,0,0],[a_xy,1,0],[a_zx,a_zy,1]], S = diag(Sx,Sy,Sz).
Expanded as on the MCU:
    u_x = Sx (y_x - b_x)
    u_y = Sx a_xy (y_x - b_x) + Sy (y_y - b_y)
    u_z = Sx a_zx (y_x - b_x) + Sy a_zy (y_y - b_y) + Sz (y_z - b_z)
Parameters are (S, b, (a_xy, a_zx, a_zy)); the thesis tables are the unit's
factory defaults and a calibration file replaces them.
"""

# Thesis Tab. 8: accelerometers, b in [g]
THESIS_ACC = ((0.900989, 0.908290, 0.934953),
              (0.091199, 0.098869, 0.091908),
              (0.005881, 0.001944, -0.000447))
# Thesis Tab. 9: gyros, b in [deg/s]
THESIS_GYRO = ((0.819243, 0.8761961, 0.856612),
               (0.002467, 0.000794, 0.001658),
               (0.146973, -0.071954, 0.343574))


def apply(params, y, u, o=0):
    """u[o:o+3] = T S (y - b) for one 3-vector ``y`` (no allocation)."""
    s, b, a = params
    ex = s[0] * (y[0] - b[0])
    ey = s[1] * (y[1] - b[1])
    u[o] = ex
    u[o + 1] = a[0] * ex + ey
    u[o + 2] = a[1] * ex + a[2] * ey + s[2] * (y[2] - b[2])


try:                                    # a Cortex-M4F board: the model on its FPU (sem_thumb)
    from mcu_twin.dsp.sem_thumb import apply9 as _apply9
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _apply9 = None


def prepare(params):
    """``params`` in the form ``apply_prepared`` takes: on a board with the assembler the nine
    float32 values of ``sem_thumb.apply9`` (exact there: a board's floats are float32), elsewhere
    ``params`` themselves."""
    if _apply9 is None:
        return params
    from array import array
    s, b, a = params
    return array("f", [s[0], s[1], s[2], b[0], b[1], b[2], a[0], a[1], a[2]])


if _apply9 is None:
    def apply_prepared(prepared, y, u, o):
        """``apply`` with ``prepare``'s parameters into ``u[o:o+3]``: the FPU kernel itself on a
        board (no call in between: the 1 ms tick runs it twice), ``apply`` elsewhere."""
        apply(prepared, y, u, o)
else:
    apply_prepared = _apply9
