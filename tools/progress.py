"""A dependency-free progress bar on stderr: simulated time, percent, speed."""
import sys
import time


class Progress:
    def __init__(self, total, label="sim", stream=None, width=30):
        self.total, self.label, self.width = float(total), label, width
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.enabled = True

    def update(self, done):
        if not self.enabled:
            return
        frac = min(1.0, done / self.total) if self.total > 0 else 1.0
        wall = max(1e-9, time.perf_counter() - self.t0)
        n = int(frac * self.width)
        self.stream.write("\r%s [%s%s] %3d%%  %.0f/%.0f s  %.0fx real time " % (
            self.label, "#" * n, "." * (self.width - n), frac * 100, done, self.total, done / wall))
        self.stream.flush()

    def close(self):
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
