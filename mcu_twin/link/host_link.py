"""The navigation unit's serial link to the host (SPEC 6.1): two ports, one protocol.

The RS-232 UART always carries the thesis layout (91 bytes a message: 79 % of 115200 baud at
100 Hz); the USB VCP carries the layout the unit announces there (``serial_frames.layout_fields``).
Status and info messages go to both ports; host requests 001 (GET info) and 003 (GET status) are
answered on the port they came from, GET info with that port's layout.  The receive callbacks
only feed the byte-fed decoders; a request is answered from there (a few bytes into the port's
transmit buffer).
"""
from mcu_twin.link import serial_frames as sf

class HostLink:
    def __init__(self, uart, vcp, vcp_fields):
        self.ports = (uart, vcp)
        self.enc = (sf.DataEncoder(sf.Layout(sf.THESIS_FIELDS)), sf.DataEncoder(sf.Layout(vcp_fields)))
        self.info = (sf.info_message(sf.THESIS_FIELDS), sf.info_message(vcp_fields))
        self.status = sf.STATUS_WAITING
        self.messages_sent = 0
        self.dec = (sf.Decoder(on_text=self._request_handler(0)), sf.Decoder(on_text=self._request_handler(1)))
        uart.on_rx(self.dec[0].feed)
        vcp.on_rx(self.dec[1].feed)

    def _request_handler(self, port):
        def handler(fields):
            if not fields:
                return
            if fields[0] == b"001":
                self.ports[port].write(self.info[port])
            elif fields[0] == b"003":
                self.ports[port].write(sf.status_message(self.status))
        return handler

    def send_status(self, text):
        """A status message (id 004) on both ports; it is also the answer to GET status from now on."""
        self.status = text
        msg = sf.status_message(text)
        self.ports[0].write(msg)
        self.ports[1].write(msg)

    def send_info(self):
        """The info message (id 002) of each port's layout."""
        self.ports[0].write(self.info[0])
        self.ports[1].write(self.info[1])

    def send_data(self, out):
        """One data message of the values ``out`` (``nav.output.NavOutput``): the thesis fields on
        the UART, the VCP layout's on the VCP (each encoder takes the fields of its layout)."""
        self.ports[0].write(self.enc[0].encode_into(out.ms, out.f, out.ll))
        self.ports[1].write(self.enc[1].encode_into(out.ms, out.f, out.ll))
        self.messages_sent += 1
