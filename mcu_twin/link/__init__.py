"""Links between the units: CAN frames (JSD -> JN) and the framed serial protocol (JN <-> host)."""
