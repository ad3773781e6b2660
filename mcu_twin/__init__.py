"""TG-INS firmware twin: the measurement unit (JSD) and the navigation unit (JN).

Everything under ``mcu_twin`` runs unchanged under CPython, under a real
MicroPython interpreter and (through ``boards/``) on a MicroPython board.  It
imports only ``array, struct, math, micropython, gc, sys, time`` and itself;
``compat`` is the one place that asks which Python it runs on.

Conventions (stated once, here):

* Body frame: FRD (ISO aircraft axes) -- x forward, y right, z down.
  Accelerometers measure specific force along +axes; gyros measure the
  right-handed rate about the axes.  Accelerometer axis i is parallel to gyro
  axis i.
* Navigation frame: NED (north, east, down), local at the vehicle.
* Names: ``vel_n`` is a velocity resolved in NED; ``mat_nb`` is the direction
  cosine matrix projecting body vectors into NED (v_n = mat_nb . v_b).
* Attitude: roll, pitch, yaw [deg at the edges, rad inside]; yaw 0..360 deg in
  outputs.
* Units: SI inside estimators ([m], [m/s], [rad], [rad/s], [m/s^2]); the wire
  units of SPEC.md at the edges (acceleration [g], rate [deg/s], magnetic
  field [mGauss], temperature [degC], latitude/longitude [deg]).
* Precision: float32 (``array('f')``) in firmware state and DSP -- the STM32F4
  FPU is single precision; double (Python float) only for NMEA -> LLA and
  LLA <-> NED conversions, where float32 loses metres.
* Constants: g0 = 9.80665 m/s^2, Earth rate 7.292115e-5 rad/s (``nav.earth``).
* Protocols (sensor frames, CAN ids, serial messages) are defined once, as
  tables, in ``drivers/`` and ``link/``; the host tools and the simulated
  devices in ``hil`` import them from here and never copy them.
"""
