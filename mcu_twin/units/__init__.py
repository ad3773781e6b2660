"""The two firmware mains: measurement unit (jsd) and navigation unit (jn)."""
