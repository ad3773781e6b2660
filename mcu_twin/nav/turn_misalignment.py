"""The x and y gyros' misalignment to z as error states (``nav.covariance.IMS``; docs/ekf.md, ``d_mis``).

A car turns about z: the x and y gyros' sensitivity to that rate -- their axes' misalignment towards
z that the calibration left, constants -- tilts the attitude by ``-C_nb [m_x m_y 0]^T`` times the
angle turned, and turns back with it.  The strapdown takes the gyros as they come (its board kernel
untouched); the estimate's compensation of each covariance interval's turn goes into the error
state after the propagation (``compensate``), where the innovations take it as a prior estimate and
the next update (or ``ekf.SLOT_PENDING``'s step) brings it to the nominal attitude."""
from mcu_twin.nav.covariance import IMS, N
from mcu_twin.nav.mechanisation import IA


class TurnMisalignment:
    def __init__(self, m):
        self.m = m                 # the estimate: x and y gyro per rad/s about z [rad] (2 floats: the
        # filter's slow states, ``Ekf.est``, where an update's estimate is added; ``pending`` False then)
        self.rot_z0 = 0.0          # the body's summed z rotation at the last covariance step [rad]
        self.pending = False       # x holds a compensation not yet applied

    def start(self, P, x, sigma, rot_z):
        """The filter's start: no estimate, the prior ``sigma`` [rad] into P, x cleared."""
        self.m[0] = self.m[1] = 0.0
        P[IMS * N + IMS] = P[(IMS + 1) * N + IMS + 1] = sigma * sigma
        self.rot_z0 = rot_z
        self.pending = False
        for i in range(N):
            x[i] = 0.0

    def turn(self, rot_z):
        """The turn about body z [rad] since the last covariance step (``rot_z``: the sum now)."""
        return rot_z - self.rot_z0

    def compensate(self, x, c, dz, rot_z):
        """After the covariance step: the estimate's attitude correction for the interval's turn
        ``dz`` [rad] (``c``: the interval's mean C_nb, row-major: ``covariance.interval_array``) into
        x; ``rot_z`` the sum from now on."""
        self.rot_z0 = rot_z
        m0, m1 = self.m[0], self.m[1]
        if m0 != 0.0 or m1 != 0.0:
            for i in range(3):
                x[IA + i] = -(c[3 * i] * m0 + c[3 * i + 1] * m1) * dz
            self.pending = True
