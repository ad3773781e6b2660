"""A serial line to another process: the master end of a pseudo-terminal whose slave a program
opens by name as it would a USB serial adapter (``/dev/pts/N``, pyserial).

A pty carries bytes, not bit timing: what the other side set as its baud rate is only stored in
the slave's termios -- which this end reads (``peer_baud``), so that a device model can still
garble what a UART at the wrong rate would receive (``wires.garble``), as on a real line.  Writes
never block: when the slave's buffer is full (nobody reads) the rest is lost and counted, as a
UART's bytes are lost on a line nobody listens to.
"""
import errno
import os
import termios
import tty

# termios speed constants -> baud [bit/s]
_SPEEDS = {getattr(termios, "B%d" % b): b for b in (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200,
                                                     230400, 460800, 921600) if hasattr(termios, "B%d" % b)}


class PtyEnd:
    """``path``: the slave's name for the other program; ``write``/``read`` on the master side."""

    def __init__(self):
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)                # no echo, no CR/LF translation: the line carries bytes
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        self.sent = self.lost = self.received = 0

    def peer_baud(self):
        """The baud rate [bit/s] the slave's user set (termios output speed; 0 if not a standard one)."""
        try:
            return _SPEEDS.get(termios.tcgetattr(self.slave)[5], 0)
        except termios.error:
            return 0

    def write(self, data):
        """Send ``data``; what does not fit into the line's buffer is lost (returns bytes sent)."""
        k = 0
        while k < len(data):
            try:
                k += os.write(self.master, data[k:])
            except OSError as e:
                if e.errno in (errno.EAGAIN, errno.EIO):    # full, or the other side is not there
                    self.lost += len(data) - k
                    break
                raise
        self.sent += k
        return k

    def read(self, n=65536):
        """What has arrived from the other side (b"" when nothing)."""
        try:
            data = os.read(self.master, n)
        except OSError as e:
            if e.errno in (errno.EAGAIN, errno.EIO):
                return b""
            raise
        self.received += len(data)
        return data

    def discard_input(self):
        """Throw away what the slave's reader has not read yet (a port opened late)."""
        try:
            termios.tcflush(self.slave, termios.TCIFLUSH)
        except termios.error:
            pass

    def close(self):
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
