"""The x and y gyros' misalignment to z as error states (``nav.covariance.IMS``; docs/ekf.md, ``d_mis``).

A car turns about z: the x and y gyros' sensitivity to that rate -- their axes' misalignment towards
z that the calibration left, constants -- tilts the attitude by ``-C_nb [m_x m_y 0]^T`` times the
angle turned, and turns back with it.  The strapdown takes the gyros as they come (its board kernel
untouched); the estimate's compensation of each covariance interval's turn goes into the error
state after the propagation (``compensate``), where the innovations take it as a prior estimate and
the next update (or ``ekf.SLOT_PENDING``'s step) brings it to the nominal attitude."""
from mcu_twin.compat import float_array
from mcu_twin.nav.covariance import IMS, M_INV, M_WZ, N
from mcu_twin.nav.mechanisation import IA

try:                                    # a Cortex-M4F board: the arithmetic on its FPU (covariance_thumb.turn)
    from mcu_twin.nav.covariance_thumb import turn as _turn
    from mcu_twin.dsp.scale_thumb import table as _table
except (ImportError, SyntaxError, ValueError):      # CPython; a MicroPython without the Thumb assembler
    _turn = None


class TurnMisalignment:
    """The filter's arrays it works on: ``m`` the estimate, ``x`` the error state, ``rot`` the body's
    summed rotation per axis, ``im`` the covariance interval's (``covariance.interval_array``)."""

    def __init__(self, m, x, rot, im):
        self.m = m                 # the estimate: x and y gyro per rad/s about z [rad] (2 floats: the
        # filter's slow states, ``Ekf.est``, where an update's estimate is added; ``pending`` False then)
        self.x, self.rot, self.im = x, rot, im
        self.z = float_array(2)    # the body's summed z rotation at the last covariance step, the interval's turn [rad]
        self.pending = False       # x holds a compensation not yet applied
        self.tab = None if _turn is None else _table(rot, im, self.z, x, m)

    def start(self, P, x, sigma, rot_z):
        """The filter's start: no estimate, the prior ``sigma`` [rad] into P, x cleared."""
        self.m[0] = self.m[1] = 0.0
        P[IMS * N + IMS] = P[(IMS + 1) * N + IMS + 1] = sigma * sigma
        self.z[0] = rot_z
        self.pending = False
        for i in range(N):
            x[i] = 0.0

    def turn(self):
        """Before the covariance step: the turn about body z since the last one (``z[1]`` [rad]) and
        its rate over the interval (``im[M_WZ]``, the error dynamics')."""
        if self.tab is not None:
            _turn(self.tab, 0)
            return
        z, im = self.z, self.im
        z[1] = self.rot[2] - z[0]
        im[M_WZ] = z[1] * im[M_INV]

    def compensate(self):
        """After the covariance step: the estimate's attitude correction for the interval's turn into
        x (by the interval's mean C_nb, ``im``'s first nine); the sum of the rotation from now on."""
        if self.tab is not None:
            if _turn(self.tab, 1):
                self.pending = True
            return
        z, c, x = self.z, self.im, self.x
        z[0] = self.rot[2]
        m0, m1 = self.m[0], self.m[1]
        if m0 != 0.0 or m1 != 0.0:
            dz = z[1]
            for i in range(3):
                x[IA + i] = -(c[3 * i] * m0 + c[3 * i + 1] * m1) * dz
            self.pending = True
