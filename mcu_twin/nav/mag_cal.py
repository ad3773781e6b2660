"""The magnetometer's iron calibration (issue 16): m = W (m_raw - b) [mGauss], body axes.

``b`` (hard iron: the field of magnetised parts that turn with the unit) and ``W`` (soft iron:
the field they bend, as its inverse -- symmetric when ``tgins calibrate mag`` fitted it, which
leaves the mounting rotation to the heading error state) come from the unit configuration
(``mag.hard_iron_mgauss``, ``mag.soft_iron_correction`` row by row); the defaults (0, identity)
leave the field as the JSD sends it.  ``correct`` writes into a preallocated list: no
allocation in the hot path beyond the float results.
"""


class MagCalibration:
    def __init__(self, cfg):
        b = cfg.get("mag", "hard_iron_mgauss")
        w = cfg.get("mag", "soft_iron_correction")
        self.b0, self.b1, self.b2 = b[0], b[1], b[2]
        self.w = [float(x) for x in w]
        self.identity = (b[0] == 0.0 and b[1] == 0.0 and b[2] == 0.0
                         and self.w == [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
        self.m = [0.0, 0.0, 0.0]            # the corrected field [mGauss]

    def correct(self, raw):
        """The corrected field of ``raw`` (3 numbers [mGauss]); ``raw`` itself when uncalibrated."""
        if self.identity:
            return raw
        x = raw[0] - self.b0
        y = raw[1] - self.b1
        z = raw[2] - self.b2
        w, m = self.w, self.m
        m[0] = w[0] * x + w[1] * y + w[2] * z
        m[1] = w[3] * x + w[4] * y + w[5] * z
        m[2] = w[6] * x + w[7] * y + w[8] * z
        return m
