"""Relay elements and relay-feedback experiments."""

from relaytune.relay.elements import SWITCHING_MODES, Relay

__all__ = ["SWITCHING_MODES", "Relay"]
