"""The quick run's hypothesis profile, ``--hypothesis-profile=quick``: a few examples a test.

Every property test here sets its own count, which a profile does not override; so each
asks ``examples(n)``: ``n`` in the full run, ``QUICK_EXAMPLES`` at most in the quick one.
"""

from __future__ import annotations

from hypothesis import settings

QUICK_EXAMPLES = 10
settings.register_profile("quick", max_examples=QUICK_EXAMPLES)


def examples(n: int) -> int:
    """``n`` examples, or at most ``QUICK_EXAMPLES`` under the quick profile."""
    return min(n, QUICK_EXAMPLES) if settings.get_current_profile_name() == "quick" else n
