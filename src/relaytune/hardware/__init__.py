"""Real rigs: the serial protocol, backends, acquisition sessions and the emulator.

==========================================  ==================================================
:func:`acquire`                             run a relay test on a rig until it converges
:class:`Backend`                            what a rig is (open, configure, start, read, ...)
:class:`SerialBackend`                      a board with the relaytune firmware (pyserial)
:class:`HostRelayBackend`                   any read/write instrument, relay on the host
:class:`HostRelay`                          the host-side relay, called once per sample
:class:`RigConfig`, :class:`Limits`         what to run, and what ends it in the safe state
:class:`Emulator`                           the real firmware core on a pty with a plant
:mod:`relaytune.hardware.protocol`          framing and messages (docs/protocol.md)
==========================================  ==================================================

pyserial (``pip install 'relaytune[hardware]'``) is imported only when a serial port is
opened; the emulator needs ``make`` and a C compiler to build the firmware core.
"""

from relaytune.hardware.backend import (
    MODES,
    Backend,
    Limits,
    RigConfig,
    RigEvent,
    RigInfo,
    RigRead,
    RigSetup,
)
from relaytune.hardware.emulator import FAULT_KINDS, Emulator, Fault
from relaytune.hardware.host_loop import HostRelay, HostRelayBackend
from relaytune.hardware.serial_backend import SerialBackend
from relaytune.hardware.session import STOP_REASONS, Acquisition, AcquisitionStatus, acquire

__all__ = [
    "FAULT_KINDS",
    "MODES",
    "STOP_REASONS",
    "Acquisition",
    "AcquisitionStatus",
    "Backend",
    "Emulator",
    "Fault",
    "HostRelay",
    "HostRelayBackend",
    "Limits",
    "RigConfig",
    "RigEvent",
    "RigInfo",
    "RigRead",
    "RigSetup",
    "SerialBackend",
    "acquire",
]
