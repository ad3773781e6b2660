"""Byte-exact device models: each emits the real bytes at the real times."""
