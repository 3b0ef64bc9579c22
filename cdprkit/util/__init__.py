"""Helpers every layer may use: atomic outputs, content hashes, the installed version."""
