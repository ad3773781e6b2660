"""Replays a HAL log into mcu_twin's JN (runs INSIDE MicroPython): ``run(events, out, unit_kw)``
writes what the firmware wrote to its VCP to ``out`` and returns (records, bytes); the unit's
configuration comes from the JSON file ``config_path``, as on a board."""
from hil.replay.mpy import hal_format as hf
from hil.replay.mpy.ports import Log, Out, Ports, Timer, run as run_log
import json

from mcu_twin import config
from mcu_twin.units.jn import ST_RUN, Jn  # noqa: F401  (ST_RUN: the replays' steady state)


class JnCan:
    def __init__(self):
        self.cb = None

    def on_rx(self, cb):
        self.cb = cb


def build(log, unit_kw, cfg):
    """The JN on replay ports of ``log`` with configuration ``cfg``: (ports, unit, {port: out}, {tag: handler})."""
    p = Ports()
    p.can = JnCan()
    p.uart = Out(log, 5, 256)
    p.vcp = Out(log, 6)
    p.systick = Timer(log)
    unit = Jn(p, cfg, **unit_kw)
    unit.start()
    d = log.d
    data = bytearray(8)                               # the controller's receive buffer

    def can_frame(can_id, at):                        # K: CAN frame id<H> + 8 bytes
        for k in range(8):
            data[k] = d[at + k]
        p.can.cb(can_id, data, 8)

    return p, unit, {5: p.uart, 6: p.vcp}, {hf.K: can_frame}


def run(events, out, unit_kw, config_path):
    log = Log(open(events, "rb").read())
    with open(config_path) as f:
        cfg = config.UnitConfig(json.load(f))           # as a board's main reads its unit.json
    p, unit, outs, extra = build(log, unit_kw, cfg)
    run_log(log, unit, p.systick, outs, extra)
    open(out, "wb").write(p.vcp.out.view())
    return log.count, p.vcp.out.n
