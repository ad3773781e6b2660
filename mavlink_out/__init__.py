"""MAVLink republishing of navigation and sensor data (ROADMAP: after the JN unit)."""
