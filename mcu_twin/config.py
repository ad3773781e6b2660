"""The unit configuration: everything the firmware knows about its own unit (issue 12).

A real unit knows its bytes and what its user wrote down: datasheet figures, the results of its
calibration (the thesis' Tab. 7-9, or ``tgins calibrate``), the installation (lever arm,
mounting) and the site's magnetic declination from a magnetic model.  Nothing else -- in
particular nothing of the simulated world -- reaches the firmware's parameters: the navigation
unit takes a ``UnitConfig`` and derives its filter tuning from it (``nav.ekf.EkfParams``).

The file is JSON, sections of numbers; whoever starts the unit reads it and hands the sections
over -- on a board ``UnitConfig(json.load(open("unit.json")))`` with MicroPython's ``json`` (the
MicroPython replay, ``hil/replay/mpy/jn_main.py``, does exactly that), on a host
``hil.rigs.system.load_unit_config``.  A key the file leaves out keeps its default below, an
unknown key is an error (a typo must not silently fall back to a default).
Where each default comes from: config/unit.json (the shipped file) and docs/ekf.md.
"""
DEFAULTS = {
    "site": {"declination_deg": 3.58},                      # WMM2015, Prague, 2015-05-20
    "gyro": {"arw_deg_sqrt_h": 0.0667, "bias_instability_deg_h": 1.0, "rrw_deg_h_sqrt_h": 0.05,
             "turn_on_bias_deg_h": 3.0, "scale_factor_ppm": 250.0,
             "axis_misalignment_deg": 0.05},
    "accel": {"vrw_mps_sqrt_h": 0.012671, "bias_instability_ug": 31.8, "turn_on_bias_ug": 150.0,
              "thermal_residual_ug": [237.0, 640.0, 2620.0], "warmup_s": 600.0,
              "thermal_span_c": 15.0, "thermal_ref_c": 39.85},
    "mag": {"heading_sigma_deg": 1.0, "heading_corr_s": 30.0, "bias_sigma_deg": 1.5, "bias_tc_s": 300.0, "latency_s": 0.010,
            # the iron calibration (``tgins calibrate mag``, nav/mag_cal.py): m = W (m_raw - b)
            "hard_iron_mgauss": [0.0, 0.0, 0.0],                                    # b [mGauss]
            "soft_iron_correction": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]},  # W, row by row
    "gps": {"cep_m": 2.5, "vertical_factor": 2.0, "corr_sigma_m": 1.5, "corr_tc_s": 300.0, "fast_tc_s": 1.0,
            "vel_sigma_mps": 0.1, "latency_s": 0.10, "latency_sigma_s": 0.05, "latency_jitter_s": 0.02,
            "min_speed_mps": 2.0},
    "install": {"gps_antenna_m": [0.0, 0.0, 0.0], "imu_to_vehicle_deg": [0.0, 0.0, 0.0], "imu_to_vehicle_sigma_deg": 0.5},
    "filter": {"gate_sigma": 4.0, "zupt": 1, "zupt_sigma_mps": 0.02, "zupt_gyro_dps": 0.5, "zupt_acc_g": 0.01,
               "zupt_gps_speed_mps": 0.3, "nhc": 1, "nhc_lateral_mps": 0.1, "nhc_vertical_mps": 0.1,
               "nhc_min_speed_mps": 3.0, "nhc_max_yaw_rate_dps": 5.0, "nhc_corr_s": 0.0,
               "zupt_corr_s": 0.0},
}


class UnitConfig:
    """``cfg.get("gps", "cep_m")``; ``UnitConfig(d)`` from a dict of sections (the file's JSON)."""

    def __init__(self, d=None):
        self.values = {}
        for sec in DEFAULTS:
            self.values[sec] = dict(DEFAULTS[sec])
        if d:
            for sec in d:
                if sec in ("comment", "sources", "unit"):
                    continue
                if sec not in DEFAULTS or not isinstance(d[sec], dict):
                    raise ValueError("unit configuration: unknown section %r" % sec)
                for k in d[sec]:
                    if k not in DEFAULTS[sec]:
                        raise ValueError("unit configuration: unknown key %r in %r" % (k, sec))
                    v = d[sec][k]
                    if isinstance(DEFAULTS[sec][k], list):
                        if not isinstance(v, list) or len(v) != len(DEFAULTS[sec][k]):
                            raise ValueError("unit configuration: %s.%s takes %d numbers" % (sec, k, len(DEFAULTS[sec][k])))
                        v = [float(x) for x in v]
                    else:
                        v = float(v)
                    self.values[sec][k] = v

    def get(self, section, key):
        return self.values[section][key]

    def __eq__(self, other):
        return isinstance(other, UnitConfig) and self.values == other.values

