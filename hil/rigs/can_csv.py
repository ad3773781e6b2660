"""A CAN log in python-can's CSV format, written from the frames as the simulated port sends them.

The same file as python-can's ``can.io.CSVWriter`` writes (header, then ``repr`` of the timestamp
[s], the id in hex, the extended / remote / error flags, the length, the data in base64 -- tested
byte for byte against it, ``tests/test_can_csv.py``), so python-can's reader and ``tgins bench``
read it as before; but without a ``can.Message`` and a writer call per frame (~660 frames a
simulated second): on the JSD side of ``tgins demo``, the process that bounds it, ~7 % of its time
(docs/speed.md).  Each line goes to the file's buffer as the frame is sent
(a run's log is on disk up to the last buffer when it stops, as python-can's is).
"""
from base64 import b64encode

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
