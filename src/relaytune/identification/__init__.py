"""identification layer."""
