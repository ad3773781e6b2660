"""The host's serial ports (pyserial): listing them, and opening one with a one-line error.

A port is a device path (``/dev/ttyUSB0``, ``COM3``, a pty's ``/dev/pts/N``) or a pyserial URL
(``socket://host:port``, ``rfc2217://...``, ``loop://``).  Opened ``exclusive`` where the
platform allows, so a port another program holds is told as busy instead of two readers
splitting its bytes.
"""


class PortError(OSError):
    """A port that cannot be opened or stopped working; its message is one line."""


def list_ports():
    """[(device, description, hardware id)] of the serial ports pyserial finds, sorted."""
    from serial.tools import list_ports
    return sorted((p.device, p.description or "", p.hwid or "") for p in list_ports.comports())


def open_port(url, baud=115200, read_timeout_s=0.05, write_timeout_s=1.0):
    """``write_timeout_s`` 0: writes never wait (a unit's UART sends whether anyone listens)."""
    import serial
    kw = {"baudrate": baud, "timeout": read_timeout_s, "write_timeout": write_timeout_s}
    if "://" not in url:
        kw["exclusive"] = True
    try:
        return serial.serial_for_url(url, **kw)
    except (serial.SerialException, OSError, ValueError) as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        if "lock" in msg.lower() or "busy" in msg.lower() or "Errno 16" in msg:
            msg = f"port {url} is busy (another program has it open): {msg}"
        elif not msg.startswith("could not open"):
            msg = f"could not open port {url}: {msg}"
        raise PortError(msg)
