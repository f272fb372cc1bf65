"""The ``relaytune`` command line (top layer: may import every other layer)."""
