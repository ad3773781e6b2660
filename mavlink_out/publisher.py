"""MAVLink out: the unit's records and status messages as MAVLink 2 (common) on a pymavlink link.

``Publisher(url)``: any connection pymavlink's ``mavutil`` opens -- ``udpout:127.0.0.1:14550``
(the ground stations' default), ``udpin:0.0.0.0:14550`` (answer whoever sends), ``tcp:HOST:PORT``,
``tcpin:...``, a serial device.  Messages go at their rates (``mapping.DEFAULT_RATES``, [Hz]) of
**wall time** -- the link's and the ground station's display's time, whatever the stream's pace:
a recording (real time), the demo (simulated ~35x faster) and a replay at any speed all load the
link alike.  A sender thread (``pump`` every ``PUMP_S``) sends each message when due with the
newest record offered (its ``time_boot_ms`` says which; while the source stalls the same record
goes again), and HEARTBEAT / SYS_STATUS whether records come or not, so a unit in its 60 s
alignment, which sends no data messages, stays on the GCS's vehicle list.  ``clock``: the wall
clock (``time.monotonic``; a test gives its own and pumps itself).

Inbound MAVLink is read and never acted on: nothing that arrives can reach the unit (the
publisher has no path to it).  What a ground station needs to settle its link is answered:
COMMAND_LONG / COMMAND_INT with COMMAND_ACK ``MAV_RESULT_UNSUPPORTED``, MISSION_REQUEST_LIST with a
MISSION_COUNT of 0 (no mission); PARAM_REQUEST_LIST is left unanswered (the unit has no MAVLink
parameters), PARAM_SET and everything else ignored.  Packets that fail their CRC, do not parse, are
cut short or carry an id the common set has not got are dropped and counted (``inbound_bad``: over
UDP the datagrams with any such bytes); every good one is counted by type (``inbound``).
"""
import collections
import socket
import struct
import threading
import time

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

from mavlink_out.mapping import DEFAULT_RATES, RECORD_MESSAGES, Mapping

SYSTEM_ID = 1
PUMP_S = 0.004              # [s] the sender thread's period: well inside the 20 ms of a 50 Hz message
CATCH_UP_MS = 250           # [ms] a hold-up of the sender shorter than this is made up (docstring of ``_due``)
COMPONENT_ID = mav.MAV_COMP_ID_AUTOPILOT1


class MavlinkError(OSError):
    """A connection URL that cannot be opened (one line)."""


def parse_rates(items):
    """``["ATTITUDE=25", ...]`` -> {name: Hz} over the defaults; 0 turns a message off."""
    rates = dict(DEFAULT_RATES)
    for item in items or []:
        name, _, hz = item.partition("=")
        name = name.strip().upper()
        if name not in rates:
            raise ValueError(f"--mavlink-rate {item!r}: no such message (one of {', '.join(sorted(rates))})")
        try:
            rates[name] = float(hz)
        except ValueError:
            raise ValueError(f"--mavlink-rate {item!r}: need NAME=HZ")
        if not 0 <= rates[name] <= 1000:
            raise ValueError(f"--mavlink-rate {item!r}: need 0 <= HZ <= 1000")
    return rates


class Publisher:
    def __init__(self, url, rates=None, names=(), system_id=SYSTEM_ID, component_id=COMPONENT_ID, clock=time.monotonic,
                 background=True):
        """``background``: a thread sends on the wall clock (``pump`` every ``PUMP_S``); without it
        the caller pumps (a test on its own ``clock``)."""
        try:
            conn = mavutil.mavlink_connection(url, source_system=system_id, source_component=component_id,
                                              autoreconnect=False)
        except Exception as e:          # pymavlink raises ValueError, OSError, serial errors for a bad URL
            raise MavlinkError(f"--mavlink {url}: cannot open it ({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})")
        conn.mav = mav.MAVLink(conn, srcSystem=system_id, srcComponent=component_id)   # MAVLink 2, common
        conn.mav.robust_parsing = True
        conn.first_byte = False         # no switch to another dialect on the first inbound byte
        self.conn = conn
        self.url = url
        self.map = Mapping(names)
        rates = dict(DEFAULT_RATES, **(rates or {}))
        self.period_ms = {k: (round(1000.0 / r) if r > 0 else None) for k, r in rates.items()}
        self.next_ms = {}
        self.clock = clock
        self.sent = {}
        self.inbound = {}
        self.inbound_bad = 0
        self.unsendable = 0             # messages not sent: a value out of the field's range
        self.counters = {}
        self.latest = None              # the newest record offered (values in the layout's order)
        self.texts = collections.deque()
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.thread = None
        if background:
            self.thread = threading.Thread(target=self._run, name="tgins-mavlink", daemon=True)
            self.thread.start()

    # ------------------------------------------------------------------ what the stream offers
    def set_layout(self, names):
        with self.lock:
            self.map.set_layout(names)

    def record(self, values, t=None):
        """The newest decoded record (values in the layout's order; ``t`` unused: the rates are
        the wall clock's, each message carries the newest record when it is due)."""
        self.latest = values

    def status(self, text, t=None):
        """A status message of the unit (id 004): a STATUSTEXT at the next pump, and the
        heartbeat's state from then on."""
        self.texts.append(text)

    def tick(self, t=None, counters=None):
        """The recorder's counters, for SYS_STATUS."""
        if counters is not None:
            self.counters = counters

    # ------------------------------------------------------------------ sending
    def _run(self):
        while not self.stop.wait(PUMP_S):
            self.pump()

    def pump(self):
        """Send what is due now: the status texts in order, the record messages with the newest
        record, HEARTBEAT and SYS_STATUS; then read what came in."""
        with self.lock:
            now = int(self.clock() * 1000.0)
            while self.texts:
                self._send(self.map.statustext(self.texts.popleft()))
            rec = self.latest
            for kind, (method, _) in RECORD_MESSAGES.items():
                if rec is not None and self._due(kind, now):
                    try:
                        msg = getattr(self.map, method)(rec)
                    except (ValueError, OverflowError):      # a value no field can carry (NaN time ...)
                        self.unsendable += 1
                        continue
                    self._send(msg)
            if self._due("HEARTBEAT", now):
                self._send(self.map.heartbeat())
            if self._due("SYS_STATUS", now):
                self._send(self.map.sys_status(self.counters))
            self.poll()

    def _send(self, msg):
        if msg is None:
            return
        try:
            self.conn.mav.send(msg)
        except (OSError, socket.error):
            return                      # a link that is not there (yet): MAVLink is lossy by design
        except struct.error:            # a value out of its field's range: not sent, counted
            self.unsendable += 1
            return
        t = msg.get_type()
        self.sent[t] = self.sent.get(t, 0) + 1

    def _due(self, kind, t_ms):
        """Is a ``kind`` message due at ``t_ms``?  On the period's grid from its first.  A sender held
        up for less than ``CATCH_UP_MS`` (or a period, if longer) keeps the grid and makes the missed
        slots up, one a pump (every ``PUMP_S``); after a longer gap the grid starts again.  (Restarted
        after every gap of a period, a loaded machine's 20-30 ms hold-ups of the thread cost a 50 Hz
        message a slot each: 44 Hz measured in CI.)"""
        p = self.period_ms.get(kind)
        if p is None:
            return False
        nxt = self.next_ms.get(kind)
        if nxt is not None and t_ms < nxt:
            return False
        self.next_ms[kind] = t_ms + p if nxt is None or t_ms - nxt >= max(p, CATCH_UP_MS) else nxt + p
        return True

    def poll(self, max_packets=1000):
        """Read what came in: counted, dropped, answered only as the module docstring says.  Over
        UDP each datagram is parsed on its own (a datagram holds whole packets: a damaged one cannot
        swallow the next); over a stream (serial, TCP) pymavlink's parser runs on."""
        if isinstance(self.conn, mavutil.mavudp):
            for _ in range(max_packets):
                try:
                    data, addr = self.conn.port.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    return
                except OSError:          # ICMP port unreachable from a GCS not (yet) listening
                    continue
                if self.conn.udp_server:                 # udpin: answer whoever sent
                    self.conn.clients.add(addr)
                    self.conn.clients_last_alive[addr] = time.time()
                parser = mav.MAVLink(None)
                parser.robust_parsing = True
                try:
                    msgs = parser.parse_buffer(data) or []
                except Exception:        # pymavlink raises on some hostile bytes (it is a parser)
                    self.inbound_bad += 1
                    continue
                bad = self.inbound_bad
                for m in msgs:
                    self._inbound(m)
                if len(parser.buf) - parser.buf_index > 0 or not msgs:
                    self.inbound_bad += 1                # a truncated packet, or bytes that are none
                self.inbound_bad = min(self.inbound_bad, bad + 1)     # a datagram is dropped once
            return
        for _ in range(max_packets):
            try:
                m = self.conn.recv_msg()
            except Exception:
                self.inbound_bad += 1
                continue
            if m is None:
                return
            self._inbound(m)

    def _inbound(self, m):
        t = m.get_type()
        if t == "BAD_DATA" or t.startswith("UNKNOWN"):     # failed its CRC, or an id not in the common set
            self.inbound_bad += 1
            return
        self.inbound[t] = self.inbound.get(t, 0) + 1
        if t in ("COMMAND_LONG", "COMMAND_INT") and getattr(m, "target_system", 0) in (0, self.conn.mav.srcSystem):
            self._send(mav.MAVLink_command_ack_message(m.command, mav.MAV_RESULT_UNSUPPORTED, 0, 0,
                                                      m.get_srcSystem(), m.get_srcComponent()))
        elif t == "MISSION_REQUEST_LIST" and m.target_system in (0, self.conn.mav.srcSystem):
            self._send(mav.MAVLink_mission_count_message(m.get_srcSystem(), m.get_srcComponent(), 0,
                                                        getattr(m, "mission_type", 0)))

    def close(self):
        """The thread stopped, what is queued sent (the last status texts), the link closed."""
        if self.thread is not None:
            self.stop.set()
            self.thread.join(5)
            self.thread = None
        self.pump()
        try:
            self.conn.close()
        except Exception:
            pass


