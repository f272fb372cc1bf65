"""Shared fixtures: headless plotting, explicit seeds, and the SPICE requirement in CI."""

from __future__ import annotations

import os
import shutil
import time

import matplotlib as mpl
import pytest

mpl.use("Agg")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture
def rng():
    """A seeded generator; tests never use the global numpy RNG."""
    import numpy as np

    return np.random.default_rng(20261212)


#: marker -> (programs that must all be on PATH, how to get them). One home for every external tool
#: the suite can use; `.ci/run` installs them all and sets RELAYTUNE_REQUIRE_TOOLS=1.
EXTERNAL_TOOLS: dict[str, tuple[tuple[str, ...], str]] = {
    "spice": (("ngspice",), "apt-get install ngspice"),
    "browser": (("chromium",), "apt-get install chromium"),
    "avr": (("avr-gcc", "avr-size"), "apt-get install gcc-avr avr-libc"),
    "simavr": (("simavr", "avr-gcc"), "apt-get install simavr gcc-avr avr-libc"),
    "cc": (("cc",), "apt-get install gcc"),
}


def missing_tools(marker: str) -> list[str]:
    """The programs of `marker` (a key of EXTERNAL_TOOLS) that are not on PATH."""
    return [prog for prog in EXTERNAL_TOOLS[marker][0] if shutil.which(prog) is None]


def _tools_required() -> bool:
    return "1" in (os.environ.get("RELAYTUNE_REQUIRE_TOOLS"), os.environ.get("RELAYTUNE_REQUIRE_NGSPICE"))


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """Skip a test whose external tool is absent, before any fixture (module-scoped ones too) runs.

    The skip is raised here, at one place, so pytest's summary folds every skip of one tool into a
    single line saying how to enable it. In CI (RELAYTUNE_REQUIRE_TOOLS=1) a missing tool fails.
    """
    for marker, (_, install) in EXTERNAL_TOOLS.items():
        if item.get_closest_marker(marker) is None:
            continue
        missing = missing_tools(marker)
        if not missing:
            continue
        if _tools_required():
            pytest.fail(f"{', '.join(missing)} required (RELAYTUNE_REQUIRE_TOOLS=1) but not on PATH; "
                        f"{install}", pytrace=False)
        pytest.skip(f"{', '.join(missing)} not on PATH; to run these tests: {install} "
                    "(.ci/run installs every tool)")


_START = time.time()


def pytest_terminal_summary(terminalreporter):
    """Say where the browser test's screenshots of this run are (CI keeps them as artefacts)."""
    from reports.chromium import artifacts_root

    base = artifacts_root() / "browser"
    shots = [p for p in base.rglob("*.png") if p.stat().st_mtime >= _START] if base.is_dir() else []
    if shots:
        terminalreporter.write_line(f"browser screenshots ({len(shots)} PNG): {base}")
