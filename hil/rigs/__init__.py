"""The rigs: the firmware units bound to the world through ``hal`` ports (``ports.py``) --
``jsd.JsdRig`` (world + measurement unit), ``system.SystemRig`` (world + JSD + CAN + navigation
unit, ending at the navigation unit's serial ports).  What is after those ports is host code
(``tools``)."""
