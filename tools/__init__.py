"""The ``tgins`` command line and the host programs behind it."""
