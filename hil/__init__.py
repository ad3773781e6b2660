"""The world around the MCUs and the rigs that bind the firmware to it (DESIGN.md 3).

Rooms: ``world/`` (truth, sensor error models, byte-exact devices, clock, wires, scenarios),
``rigs/`` (the ``hal`` ports on the world, the JSD rig, the whole-system rig), ``replay/`` (the
MicroPython replay harness).  A run is a pure function of (scenario, parameters, seed): the same
seed gives the same bytes on any machine.  Time is integer nanoseconds everywhere
(``world.clock.SimClock``), so no float round-off decides the order of events.
"""
