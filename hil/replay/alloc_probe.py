"""Where a unit's heap goes on the float32 board: the bytes each wrapped function allocates per call.

``code(functions, start)`` gives the two pieces of MicroPython that ``hil.replay.jsd.run_m4``
runs before and after the replay (its ``probe``): before, each function ``module.Class.method``
(or ``module.function``, class None: seen where it is called through its module, ``cov.f(...)``)
is replaced by a wrapper of the same arity that reads ``gc.mem_alloc()`` around the call; the
counting starts at the ``start``-th call of the first function (the unit's steady state: for the
JN, strapdown steps after the filter started) and the totals are printed after it.  Counts are
inclusive (a function's callees are in it) and a call during which a garbage collection ran
reads low -- so the functions that collect (the JN's ``_step``, ``service``) are not for this.
The wrappers cost instructions: a probed replay's budgets are not the unit's.
``results(lines, functions)`` reads the printed totals back.
"""

# the JN's functions: (module, class, method, arguments after self); the first one starts the count
JN_FUNCTIONS = (
    ("mcu_twin.nav.ekf", "Ekf", "predict", 3),
    ("mcu_twin.nav.mechanisation", "Mechanisation", "step", 3),
    ("mcu_twin.nav.ekf", "Ekf", "propagate", 0),
    ("mcu_twin.nav.ekf", "Ekf", "_inject", 0),
    ("mcu_twin.nav.ekf", "Ekf", "_scalar", 5),
    ("mcu_twin.nav.ekf", "Ekf", "update_gps_deg", 6),
    ("mcu_twin.nav.ekf", "Ekf", "update_velocity", 4),
    ("mcu_twin.nav.ekf", "Ekf", "update_mag", 3),
    ("mcu_twin.nav.ekf", "Ekf", "update_mag_staged", 0),
    ("mcu_twin.nav.ekf", "Ekf", "update_zero_velocity", 1),
    ("mcu_twin.nav.ekf", "Ekf", "update_nhc", 2),
    ("mcu_twin.nav.aiding.gps", "GpsAiding", "fuse", 4),
    ("mcu_twin.nav.aiding.mag", "MagAiding", "fuse", 4),
    ("mcu_twin.nav.aiding.zupt", "ZuptAiding", "fuse", 5),
    ("mcu_twin.nav.aiding.nhc", "NhcAiding", "fuse", 2),
    ("mcu_twin.units.jn", "Jn", "_output", 0),
    ("mcu_twin.nav.output", "NavOutput", "fill", 5),
    ("mcu_twin.link.host_link", "HostLink", "send_data", 1),
    ("mcu_twin.link.jsd_data", "JsdData", "serve", 0),
    ("mcu_twin.link.jsd_data", "JsdData", "imu_time", 1),
    # inside Ekf.propagate (the covariance step): what its heap goes to
    ("mcu_twin.nav.covariance", None, "interval_means", 2),
    ("mcu_twin.nav.covariance", None, "error_dynamics", 2),
    ("mcu_twin.nav.covariance", None, "propagate", 6),
    ("mcu_twin.nav.process_noise", "StepNoise", "add", 5),
    ("mcu_twin.nav.process_noise", "StepNoise", "_decays", 2),
    ("mcu_twin.nav.process_noise", None, "thermal_steps", 4),
    ("mcu_twin.nav.turn_misalignment", "TurnMisalignment", "turn", 0),
    ("mcu_twin.nav.turn_misalignment", "TurnMisalignment", "compensate", 0),
)


def code(functions, start):
    """(before, after): the wrappers and the printing of ``P index calls bytes`` per function."""
    n = len(functions)
    lines = ["import gc", "_pa = [0] * %d" % n, "_pc = [0] * %d" % n, "_pn = [0]"]
    for i, (mod, cls, meth, nargs) in enumerate(functions):
        sig = ", ".join(([] if cls is None else ["self"]) + ["a%d" % k for k in range(nargs)])
        owner = "_pm%d" % i if cls is None else "_pm%d.%s" % (i, cls)
        count = ["    _pn[0] += 1"] if i == 0 else []
        lines += ["import %s as _pm%d" % (mod, i), "_pf%d = %s.%s" % (i, owner, meth),
                  "def _pw%d(%s):" % (i, sig)] + count + [
                  "    m = gc.mem_alloc()",
                  "    r = _pf%d(%s)" % (i, sig),
                  "    if _pn[0] > %d:" % start,
                  "        _pa[%d] += gc.mem_alloc() - m" % i,
                  "        _pc[%d] += 1" % i,
                  "    return r",
                  "%s.%s = _pw%d" % (owner, meth, i)]
    after = ["for _i in range(%d):" % n, "    print('P', _i, _pc[_i], _pa[_i])"]
    return "\n".join(lines) + "\n", "\n".join(after) + "\n"


def results(lines, functions):
    """{"Class.method": (calls, bytes)} from the probe's printed lines (``run_m4``'s "probe")."""
    out = {}
    for ln in lines:
        i, calls, nbytes = (int(x) for x in ln.split())
        mod, cls, meth, _ = functions[i]
        out["%s.%s" % (cls or mod.rsplit(".", 1)[-1], meth)] = (calls, nbytes)
    return out
