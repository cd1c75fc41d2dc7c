"""Packaged scenario defaults (``<name>.toml``) and the scenario runners."""
