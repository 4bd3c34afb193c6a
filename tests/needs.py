"""Skip markers for tests that need an optional extra (the core install runs the rest)."""

import pytest

from graspopt._optional import available, install_hint


def needs(*modules: str) -> pytest.MarkDecorator:
    """Skip unless every import name in ``modules`` imports (e.g. ``needs("fcl")``)."""
    missing = [m for m in modules if not available(m)]
    reason = f"needs {', '.join(missing)}: {install_hint(missing[0])}" if missing else ""
    return pytest.mark.skipif(bool(missing), reason=reason)


FCL = needs("fcl")
MATPLOTLIB = needs("matplotlib")
CVXPY = needs("cvxpy")
