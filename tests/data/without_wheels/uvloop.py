"""Stands in for a platform without a uvloop wheel: importing it fails (``service_helpers.PROTOCOLS``)."""

raise ImportError("uvloop: no wheel for this platform (simulated by the tests)")
