"""A CAN log in python-can's CSV format: written from the frames as the simulated port sends them,
and read back into frames.

The same file as python-can's ``can.io.CSVWriter`` writes (header, then ``repr`` of the timestamp
[s], the id in hex, the extended / remote / error flags, the length, the data in base64 -- tested
byte for byte against it, ``tests/test_can_csv.py``), so python-can's reader and ``tgins bench``
read it as before; but without a ``can.Message`` and a writer call per frame (~660 frames a
simulated second): on the JSD side of ``tgins demo``, the process that bounds it, ~7 % of its time
(docs/speed.md).  Each line goes to the file's buffer as the frame is sent
(a run's log is on disk up to the last buffer when it stops, as python-can's is).  The reader
parses the lines as python-can's ``CSVReader`` does (tested against it), again without a message
object a frame: ~2x less CPU than python-can's reader (``benchmarks/bench_can_csv.py``).
"""
from base64 import b64decode, b64encode

HEADER = "timestamp,arbitration_id,extended,remote,error,dlc,data\n"     # python-can's CSVWriter's


class CsvFrameLog:
    """``frame(t_ns, can_id, payload)`` per standard data frame sent (``ports.SimCan.log``)."""

    def __init__(self, path):
        self.file = open(path, "w", encoding="utf-8")
        self.file.write(HEADER)

    def frame(self, t_ns, can_id, payload):
        """One standard (11-bit) data frame sent at ``t_ns`` [ns] of simulated time."""
        self.file.write("%r,%s,0,0,0,%d,%s\n" % (t_ns / 1e9, hex(can_id), len(payload),
                                                  b64encode(payload).decode("ascii")))

    def stop(self):
        """Flush and close (python-can's writers' name for it)."""
        if self.file is not None:
            self.file.close()
            self.file = None


class CsvFrameReader:
    """The records of a python-can CSV file, in file order, as ``(timestamp [s], id, remote,
    error, data)``: the header skipped, each line split and converted as ``can.io.CSVReader``
    does (a malformed line raises ``ValueError``).  Opens the file at once (``OSError``)."""

    def __init__(self, path):
        self.file = open(path, "r", encoding="utf-8")

    def __iter__(self):
        f = self.file
        if not f.readline():                # only a header, or nothing: no records
            return
        for line in f:
            ts, can_id, _extended, remote, error, dlc, data = line.split(",")
            int(dlc)                        # parsed as python-can parses it (a bad one is an error)
            yield float(ts), int(can_id, 16), remote == "1", error == "1", b64decode(data)
        self.stop()

    def stop(self):
        if self.file is not None:
            self.file.close()
            self.file = None
