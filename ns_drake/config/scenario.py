"""Compatibility alias: import from ``ns_drake.config`` instead (kept while callers move)."""

from ns_drake.config import *  # noqa: F403
from ns_drake.config import __all__  # noqa: F401
