"""Stands in for a platform without a httptools wheel: importing it fails (``service_helpers.PROTOCOLS``)."""

raise ImportError("httptools: no wheel for this platform (simulated by the tests)")
