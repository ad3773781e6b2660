"""The world: truth trajectory, sensor error models, byte-exact device models, the deterministic
clock and the wires between them -- everything outside the measurement unit's ports.  It knows
the firmware only by the protocol tables of ``mcu_twin``; it imports nothing of the rigs, the
replay harness or the host tools."""
