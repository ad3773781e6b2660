"""Modules that run INSIDE MicroPython (copied to its /lib as ``hil.replay.mpy``): the HAL-log
format table (also read by the host), replay ports, and the two units' replay mains."""
