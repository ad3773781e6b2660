"""The world around the MCUs: truth trajectory, sensor error models, byte-exact
device models, a deterministic simulated clock and the wires between them.

A run is a pure function of (scenario, parameters, seed): the same seed gives
the same bytes on any machine.  Time is integer nanoseconds everywhere
(``clock.SimClock``), so no float round-off decides the order of events.
"""
