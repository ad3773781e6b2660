"""A look inside the navigation-unit twin that only a simulation has: its filter's own state and
covariance, sampled once a second through the navigation-filter interface (``nav.ekf``), for
consistency (NEES, ``estimator.metrics.nees``).  A real unit gives the host only its serial bytes
(the extended layout carries the standard deviations, not the covariance)."""
import numpy as np

N_NAV9 = 9          # position, velocity, attitude: the errors NEES compares with the truth


class FilterProbe:
    """``unit``: the navigation unit (its ``filter``, and ``epoch_ms``: the filter's time origin)."""

    def __init__(self, clock, unit, period_ns=1_000_000_000):
        self.unit = unit
        self.samples = []
        clock.every(period_ns, self._sample, first_ns=period_ns)

    def _sample(self, t_ns):
        f = self.unit.filter
        P = f.covariance()
        nav = f.nav
        if nav.running and P is not None:
            n = int(round(len(P) ** 0.5))
            P = np.frombuffer(P, dtype=np.float32).reshape(n, n).astype(float)
            self.samples.append((nav.t + self.unit.epoch_ms / 1000.0, nav.lat, nav.lon, nav.h, list(nav.v), list(nav.q),
                                 P[:N_NAV9, :N_NAV9].copy()))

    def arrays(self):
        """The samples as arrays: ``t`` [s, on the unit's time axis: the epoch added], ``lat``, ``lon`` [rad], ``h`` [m], ``vel_ned`` (n x 3)
        [m/s], ``q_nb`` (n x 4, w x y z), ``P`` (n x 9 x 9: position NED [m], velocity [m/s],
        attitude error [rad])."""
        s = self.samples
        return {"t": np.array([x[0] for x in s]), "lat": np.array([x[1] for x in s]),
                "lon": np.array([x[2] for x in s]), "h": np.array([x[3] for x in s]),
                "vel_ned": np.array([x[4] for x in s]).reshape(-1, 3), "q_nb": np.array([x[5] for x in s]).reshape(-1, 4),
                "P": np.array([x[6] for x in s]).reshape(-1, N_NAV9, N_NAV9)}
