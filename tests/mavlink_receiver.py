"""A ground station in its own process for the MAVLink tests: pymavlink listening on
udpin:127.0.0.1:PORT, every message to a JSON-lines file with its arrival time; until IDLE_S
without a packet once the first has come (up to FIRST_WAIT_S, 180 s, for that first one: a
sender that boots a unit first may take long on a loaded machine).  ``--gcs``: on the first heartbeat it also commands the vehicle as a ground
station might (arm, a parameter, a mode, the mission list) and sends fuzzed bytes: a unit that
obeyed would change its output.
usage: python tests/mavlink_receiver.py PORT OUT.jsonl IDLE_S [--gcs]"""
import json
import random
import socket
import sys
import time

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

FIRST_WAIT_S = 180.0  # [s] how long the first packet may take


def main():
    port, out_path, idle = int(sys.argv[1]), sys.argv[2], float(sys.argv[3])
    gcs = "--gcs" in sys.argv
    c = mavutil.mavlink_connection("udpin:127.0.0.1:%d" % port, source_system=255, source_component=190)
    c.mav = mav.MAVLink(c, srcSystem=255, srcComponent=190)
    c.mav.robust_parsing = True
    c.first_byte = False
    try:
        c.port.setsockopt(socket.SOL_SOCKET, 33, 1 << 23)        # SO_RCVBUFFORCE (root), else SO_RCVBUF
    except OSError:
        c.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 23)
    print("READY", flush=True)
    out = open(out_path, "w")
    start = time.monotonic()
    last = None
    commanded = False
    n = 0
    while (time.monotonic() - last < idle) if last is not None else (time.monotonic() - start < FIRST_WAIT_S):
        m = c.recv_match(blocking=True, timeout=0.1)
        if m is None:
            continue
        now = time.monotonic()
        last = now
        n += 1
        d = m.to_dict()
        d["_t"] = now
        d["_src"] = [m.get_srcSystem(), m.get_srcComponent()]
        out.write(json.dumps(d, default=lambda x: list(x) if isinstance(x, (bytes, bytearray)) else str(x)) + "\n")
        if gcs and not commanded and d["mavpackettype"] == "HEARTBEAT":
            commanded = True
            command(c, m.get_srcSystem(), m.get_srcComponent())
    out.close()
    print("GOT", n, flush=True)


def command(c, sysid, compid):
    """What a GCS sends, then hostile bytes: each kind a few times."""
    rng = random.Random(5)
    for _ in range(3):
        c.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)
        c.mav.command_long_send(sysid, compid, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        c.mav.command_long_send(sysid, compid, mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0, 1, 0, 0, 0, 0, 0, 0)
        c.mav.param_set_send(sysid, compid, b"EKF_ENABLE", 0.0, mav.MAV_PARAM_TYPE_REAL32)
        c.mav.param_request_list_send(sysid, compid)
        c.mav.set_mode_send(sysid, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4)
        c.mav.mission_request_list_send(sysid, compid)
    good = c.mav.command_long_encode(sysid, compid, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(c.mav)
    for k in range(200):
        b = bytearray(good)
        if k % 2:
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)         # a bit flipped: its CRC fails
        else:
            b = bytearray(rng.randrange(256) for _ in range(rng.randint(1, 280)))
            b[0] = 0xFD                                               # noise that starts like a frame
        c.write(bytes(b))


if __name__ == "__main__":
    main()
