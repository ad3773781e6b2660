"""Deterministic discrete-event clock.

Time is an integer count of nanoseconds since scenario start.  Events with
the same time run in the order they were scheduled (a sequence number breaks
ties), so a run never depends on hash order or float round-off.  The clock
jumps from event to event: a simulated hour costs what its events cost.
"""
import heapq

NS_PER_S = 1_000_000_000
NS_PER_MS = 1_000_000
NS_PER_US = 1_000


def s_to_ns(t_s):
    """Seconds -> integer nanoseconds (rounded)."""
    return int(round(t_s * NS_PER_S))


class SimClock:
    """Event scheduler: ``at``/``after``/``every``, then ``run_until``."""

    def __init__(self):
        self.now_ns = 0
        self._heap = []
        self.seq = 0                # sequence number of the newest scheduled event (ties run in order)
        self.events_run = 0

    def at(self, t_ns, fn, *args):
        """Run ``fn(*args)`` at absolute time ``t_ns`` (not before now)."""
        if t_ns < self.now_ns:
            raise ValueError(f"cannot schedule in the past: {t_ns} < {self.now_ns}")
        self.seq += 1
        heapq.heappush(self._heap, (t_ns, self.seq, fn, args))

    def after(self, dt_ns, fn, *args):
        self.at(self.now_ns + dt_ns, fn, *args)

    def every(self, period_ns, fn, first_ns=None, until_ns=None):
        """Call ``fn(t_ns)`` periodically from ``first_ns`` (default: one period from now).

        Periods are exact integers: the k-th call is at ``first_ns + k*period_ns``.
        ``fn`` may return False to stop the series.
        """
        start = self.now_ns + period_ns if first_ns is None else first_ns
        state = [0]

        def tick():
            t = start + state[0] * period_ns
            if until_ns is not None and t > until_ns:
                return
            if fn(t) is False:
                return
            state[0] += 1
            self.at(start + state[0] * period_ns, tick)

        self.at(start, tick)

    def next_time(self):
        return self._heap[0][0] if self._heap else None

    def run_until(self, t_end_ns):
        """Run every event with time <= ``t_end_ns``; leave the clock at ``t_end_ns``."""
        heap = self._heap
        pop = heapq.heappop
        n = 0
        try:
            while heap and heap[0][0] <= t_end_ns:
                t, _, fn, args = pop(heap)
                self.now_ns = t
                fn(*args)
                n += 1
        finally:
            self.events_run += n
        self.now_ns = max(self.now_ns, t_end_ns)


class SameInstant:
    """Callbacks due at one instant, requested one after another, run as one clock event.

    A request joins the pending batch only when it is for the same instant and
    nothing else was scheduled since, so the order of execution is exactly that
    of separate events (e.g. the DRDY edges of ADCs that share a clock).
    Same interface as ``SimClock.at``.
    """

    def __init__(self, clock):
        self.clock = clock
        self._t = -1
        self._seq = -1
        self._calls = None

    def at(self, t_ns, fn, *args):
        c = self.clock
        if t_ns == self._t and c.seq == self._seq:
            self._calls.append((fn, args))
            return
        calls = [(fn, args)]
        self._calls, self._t = calls, t_ns
        c.at(t_ns, self._run, calls)
        self._seq = c.seq

    def _run(self, calls):
        if calls is self._calls:
            self._t = -1            # running: later requests make a new event
        for fn, args in calls:
            fn(*args)
