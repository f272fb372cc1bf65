"""The examples in every docstring of relaytune run as written (numpydoc Examples are doctests).

Each module of the package is one test: its examples run in a fresh working directory (an
example that writes a file writes it there) with ``ELLIPSIS`` and ``NORMALIZE_WHITESPACE``.
A module whose import needs an optional extra that is not installed is skipped, saying which.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil
import types

import pytest

import relaytune

#: top-level import name of an optional dependency -> the extra that installs it
EXTRAS = {"sklearn": "ml", "xgboost": "ml", "skops": "ml", "serial": "hardware",
          "dask": "dist", "distributed": "dist"}

#: Modules whose examples are known to be stale (module -> what is wrong). The xfail is strict:
#: once an entry is fixed, the run fails until the entry is deleted here. Empty today.
KNOWN_FAILING: dict[str, str] = {}

FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _module_names() -> list[str]:
    names = {"relaytune"}
    for info in pkgutil.walk_packages(relaytune.__path__, "relaytune.", onerror=lambda _name: None):
        names.add(info.name)
    return sorted(names)


MODULES = _module_names()


def _import(name: str):
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        extra = EXTRAS.get((exc.name or "").partition(".")[0])
        if extra is None:
            raise
        pytest.skip(f"{name} needs the [{extra}] extra ({exc.name} is missing): "
                    f"pip install 'relaytune[{extra}]'")


def _params():
    for name in MODULES:
        marks = ([pytest.mark.xfail(strict=True, reason=KNOWN_FAILING[name])]
                 if name in KNOWN_FAILING else [])
        yield pytest.param(name, marks=marks, id=name)


def test_walk_finds_the_package():
    """The walk sees every layer (a broken walk would make the examples test vacuous)."""
    layers = {name.split(".")[1] for name in MODULES if name.count(".") >= 1}
    assert {"plants", "signals", "relay", "identification", "tuning", "reports", "cli"} <= layers
    assert len(MODULES) > 100


def test_known_failures_are_modules():
    """Every listed failure names a real module (a stale name would silently xfail nothing)."""
    assert set(KNOWN_FAILING) <= set(MODULES)


def _run_examples(module: types.ModuleType) -> tuple[int, int, str]:
    """Failures, examples tried and the report of every docstring example defined in `module`."""
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    report: list[str] = []
    for test in finder.find(module, module.__name__):  # objects defined here (re-exports are found at home)
        runner.run(test, out=report.append)
    return runner.failures, runner.tries, "".join(report)


@pytest.mark.parametrize("name", list(_params()))
def test_docstring_examples_run(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    failures, tries, report = _run_examples(_import(name))
    assert failures == 0, f"{failures} of {tries} examples failed in {name}:\n{report}"


def test_a_wrong_example_fails(tmp_path, monkeypatch):
    """The check sees a wrong expected output (a runner that found nothing would pass everything)."""
    (tmp_path / "sample_bad_doc.py").write_text(
        'def double(x):\n    """Twice `x`.\n\n    >>> double(2)\n    5\n    >>> double(0)\n    0\n    """\n'
        "    return 2 * x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    failures, tries, report = _run_examples(importlib.import_module("sample_bad_doc"))
    assert (failures, tries) == (1, 2)
    assert "Expected:\n    5\nGot:\n    4" in report
