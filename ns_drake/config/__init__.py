"""Scenarios: typed dataclasses for every number a user may change, and their loading."""
