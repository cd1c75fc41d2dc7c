"""Packaged scenarios: defaults in ``<name>.toml``, the runner hooks in ``<name>.py``."""
from __future__ import annotations

import importlib


def get(name: str):
    """The scenario object for ``name``, or None if only its parameters exist yet."""
    try:
        mod = importlib.import_module(f"{__name__}.{name}")
    except ModuleNotFoundError:
        return None
    return mod.SCENARIO


def extra_schemas(name: str) -> dict:
    sc = get(name)
    return sc.extra_schemas if sc is not None else {}
