"""The seeds of the randomised tests: fixed in CI, so that a failure there reproduces; random
locally (more inputs over time), and shown so that a local failure reproduces too.

CI is "the environment variable CI is set and not false" (GitHub Actions, GitLab and .ci/run set
``CI=true``).  The hypothesis tests take their profile from tests/conftest.py: ``ci``
(derandomized: the same examples every run) or ``dev`` (random; a failure prints its
``@reproduce_failure`` blob).  The FMI fuzz (tests/test_fmi_call_fuzz.py) drives hypothesis in
subprocesses with :data:`FMI_FUZZ_SEED`.
"""
from __future__ import annotations

import os
import random

#: CI's fixed seed of the FMI call fuzz (any value: fixed is what matters).
CI_SEED = 19
IN_CI = os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def fuzz_seed(env_var: str) -> int:
    """``$env_var`` if set (to replay a run), else :data:`CI_SEED` in CI, else a random one."""
    given = os.environ.get(env_var, "").strip()
    if given:
        return int(given)
    return CI_SEED if IN_CI else random.randrange(2**31)


#: The seed of this session's FMI call fuzz; $WHEELRAIL_FMI_FUZZ_SEED replays one.
FMI_FUZZ_SEED = fuzz_seed("WHEELRAIL_FMI_FUZZ_SEED")
