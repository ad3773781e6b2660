# ruff: noqa: F821 -- runs after hil/mpy_replay_ports.py, which defines Log, the ports and struct
# Runs INSIDE MicroPython after hil/mpy_replay_ports.py: replays a hal_log into mcu_twin's JN.
# Globals set by the caller: EVENTS (path of the log), OUT (path for the VCP bytes), UNIT_KW.
from mcu_twin.units.jn import Jn


class JnCan:
    def __init__(self):
        self.cb = None

    def on_rx(self, cb):
        self.cb = cb


class Ports:
    pass


data = open(EVENTS, "rb").read()
log = Log(data)
p = Ports()
p.can = JnCan()
p.uart = Out(log, 5)
p.vcp = Out(log, 6)
p.systick = Timer(log)
unit = Jn(p, **UNIT_KW)
unit.start()


def can_frame(lg):                                    # K: CAN frame id<H> + 8 bytes
    d = lg.d
    cid = d[lg.i] | (d[lg.i + 1] << 8)
    frame = bytes(d[lg.i + 2:lg.i + 10])
    lg.i += 10
    p.can.cb(cid, frame, 8)


run(log, unit, p.systick, {5: p.uart, 6: p.vcp}, {0x4B: can_frame})
open(OUT, "wb").write(p.vcp.out)
print(log.count, len(p.vcp.out))
