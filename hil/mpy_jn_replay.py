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
ports = {5: p.uart, 6: p.vcp}
rxbuf = bytearray(512)
d = data
end = len(d)
while log.i < end:
    tag = d[log.i]
    log.i += 1
    log.count += 1
    if tag == 0x56:                                   # V
        t = struct.unpack_from("<q", d, log.i)[0]
        log.i += 8
        unit.service(t)
    elif tag == 0x4B:                                 # K: CAN frame id<H> + 8 bytes
        cid = d[log.i] | (d[log.i + 1] << 8)
        frame = bytes(d[log.i + 2:log.i + 10])
        log.i += 10
        p.can.cb(cid, frame, 8)
    elif tag == 0x54:                                 # T
        p.systick.cb(p.systick)
    elif tag == 0x52:                                 # R
        k, n = struct.unpack_from("<BH", d, log.i)
        log.i += 3
        for j in range(n):
            rxbuf[j] = d[log.i + j]
        log.i += n
        ports[k].cb(rxbuf, n)
    else:
        raise Divergence("at byte %d: recorded %s, but the firmware did not ask for it" % (log.i - 1, chr(tag)))
open(OUT, "wb").write(p.vcp.out)
print(log.count, len(p.vcp.out))
