"""Doctests whose examples need an optional extra are skipped where it is not installed.

The tests of those modules skip themselves alike, with the reason.
"""

import importlib.util

import pytest

# module path -> the package its docstring examples import, and the extra that installs it
_NEEDS = {"src/trajik/timing.py": ("toppra", "timing")}


def pytest_collection_modifyitems(config, items):
    """Mark the doctests of each module in ``_NEEDS`` skipped when its package is missing."""
    for path, (package, extra) in _NEEDS.items():
        if importlib.util.find_spec(package) is not None:
            continue
        skip = pytest.mark.skip(reason=f"needs {package}: pip install 'trajik[{extra}]'")
        for item in items:
            if item.nodeid.startswith(path):
                item.add_marker(skip)
