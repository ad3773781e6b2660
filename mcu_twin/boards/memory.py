"""A MicroPython target's memory by address (``uctypes``: the unix, WebAssembly and STM32 ports all
have it; CPython has none).  Only ``compat.byte_view`` and the Thumb kernels' address tables
(``dsp.scale_thumb.table``) come here: the firmware's own modules stay on the portable set."""
import uctypes


def addressof(buf):
    """The address of ``buf``'s data (an ``array`` or ``bytearray``; it must not be resized after)."""
    return uctypes.addressof(buf)


def bytes_at(buf, start, n):
    """Bytes ``start``..``start + n`` of ``buf``'s data as a writable ``bytearray`` over that memory,
    without a copy (``compat.byte_view``)."""
    return uctypes.bytearray_at(uctypes.addressof(buf) + start, n)
