"""Device bring-up for the world alone (no firmware attached).

Plays the measurement unit's configuration traffic from the protocol tables
in ``mcu_twin.drivers`` -- the HMR-2300 command sequence, then the u-blox baud
search (CFG-PRT 115200 at every supported baud) and CFG-RATE 200 ms at
115200 -- without checking replies, so that the recorded device streams are
what a configured unit streams.  With the JSD twin attached (issue 3) the
firmware's own drivers do this and check every reply.
"""
from mcu_twin.drivers import hmr2300, neo6
from hil.world.clock import NS_PER_MS


def schedule(world, t0_ms=500):
    clock = world.clock
    t = t0_ms * NS_PER_MS
    for cmd, _reply in hmr2300.CONFIG_SEQUENCE:
        clock.at(t, world.mag_rx.send, t, cmd)
        t += 50 * NS_PER_MS
    t = (t0_ms + 100) * NS_PER_MS
    for baud in neo6.BAUD_RATES:
        clock.at(t, _send_at_baud, world.gps_rx, baud, neo6.CFG_PRT_115200)
        t += 100 * NS_PER_MS
    clock.at(t, _send_at_baud, world.gps_rx, neo6.BAUD, neo6.CFG_RATE_200MS)


def _send_at_baud(line, baud, data):
    line.set_baud(baud)
    line.send(line.clock.now_ns, data)
