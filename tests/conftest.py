"""Test-suite settings: hypothesis draws the same examples on every run by default.

The suite is a gate (CI), so it should not turn red on a new random draw; hunting for new
counterexamples is a separate, explicit run: ``HYPOTHESIS_PROFILE=explore python -m pytest``.
"""

import os

from hypothesis import settings

settings.register_profile("default", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
