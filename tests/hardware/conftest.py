"""Fixtures of the rig tests: the firmware core built once per session, emulators, the CLI."""

from __future__ import annotations

import math

import pytest

from rig_helpers import FIRMWARE


@pytest.fixture(scope="session")
def firmware_lib(tmp_path_factory):
    """The firmware core compiled for this computer (tests using it carry the `cc` marker)."""
    from relaytune.hardware.firmware import FirmwareLibrary, build_firmware_library

    return FirmwareLibrary.load(build_firmware_library(FIRMWARE, build_dir=tmp_path_factory.mktemp("fw")))


@pytest.fixture
def make_emulator(firmware_lib):
    """Emulators on ptys, fast by default, all closed at the end of the test."""
    from relaytune.hardware import Emulator

    made = []

    def make(plant, **kw):
        kw.setdefault("y_range", (-2.0, 2.0))
        kw.setdefault("u_range", (-2.0, 2.0))
        kw.setdefault("speed", math.inf)
        kw.setdefault("library", firmware_lib)
        emu = Emulator(plant, **kw)
        made.append(emu)
        emu.start()
        return emu

    yield make
    for emu in made:
        emu.close()
