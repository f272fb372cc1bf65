"""House rules the build checks (CONTRIBUTING and the style notes say them; this file makes them hold).

Each rule is a small function that takes what it checks (a source tree, a module, a command
module's name) and returns the violations as lines; the tests run every rule on the package,
and ``test_rule_catches_a_bad_sample`` runs each one on a deliberately bad sample in a temporary
directory, so no rule can silently check nothing.

Exceptions to a rule are named below, each with its reason; an entry that no longer breaks its
rule fails the run (``test_exemptions_are_still_needed``), so the lists only shrink.
"""

from __future__ import annotations

import ast
import builtins
import importlib
import inspect
import json
import os
import pkgutil
import subprocess
import sys
import tomllib
import types
from collections.abc import Iterator
from pathlib import Path

import pytest

import relaytune
import relaytune.exceptions
from relaytune.cli._registry import COMMANDS

SRC = Path(relaytune.__file__).parent
MAX_LINES = 600

#: module (relative to the package) -> why it may exceed MAX_LINES
LONG_MODULES: dict[str, str] = {}

#: verbs a public function may start with (``verb_noun``: simulate_*, measure_*, identify_* ...)
VERBS = frozenset({
    "acquire", "analyze", "check", "compare", "compile", "convert", "detect", "evaluate", "extract", "find", "format",
    "generate", "get", "identify", "load", "make", "measure", "normalize", "optimize", "parse", "plot",
    "open", "predict", "read", "recommend", "reduce", "render", "reproduce", "resample", "run", "sample",
    "save", "simulate", "split", "stream", "sweep", "tune", "write",
})

#: public functions named for what they return rather than by a verb, and why
NOUN_FUNCTIONS = {
    # queries of the engine's compiled state, read as a table (numba's own dispatcher.stats)
    **dict.fromkeys(["kernel_status", "simulation_kernels"], "a query of the compiled kernels"),
    # closed forms named after their method and structure, as python-control's describing_function
    **dict.fromkeys(["describing_function", "df_fopdt", "df_ifopdt", "df_ipdt", "df_sopdt",
                     "df_thesis_sopdt", "df_ufopdt", "exact_fopdt", "exact_fopdt_asymmetric",
                     "exact_fopdt_unknown_gain", "exact_ifopdt", "exact_ipdt", "exact_sopdt",
                     "exact_ufopdt"], "a closed form named after its method and structure"),
    # conversions read as ``a_to_b`` / ``as_b`` / ``b_from_a`` (numpy's asarray, control's tf2ss)
    **dict.fromkeys(["ideal_to_parallel", "ideal_to_series", "parallel_to_ideal", "series_to_ideal",
                     "as_plant", "plant_from_control", "ultimate_from_relay"], "a conversion"),
    # context managers read as ``with atomic_write(path)`` (tempfile.NamedTemporaryFile does the same)
    **dict.fromkeys(["atomic_directory", "atomic_path", "atomic_paths", "atomic_write", "atomic_write_bytes",
                     "atomic_write_text"],
                    "a context manager"),
    # quantities of the field, named as python-control names step_response and stability_margins
    **dict.fromkeys(["step_response", "sampled_frequency_response", "robustness",
                     "ultimate_point", "frequency_grid", "waveform_misfit", "u_noise_std",
                     "closed_form_estimates", "data_statistics", "reference_model", "reference_targets",
                     "default_duration", "default_step", "default_model_dir", "sidecar_path",
                     "netlist_text", "spice_table", "thesis_labels", "plant_splits", "method_names",
                     "structure_of"], "a quantity of the field, named for what it returns"),
}

#: public functions allowed to return a bare fixed-size tuple, and why (none: a NamedTuple unpacks
#: the same way and names its fields)
TUPLE_RETURNS: dict[str, str] = {}

#: modules that may raise a built-in exception class, and why
BUILTIN_RAISES = {
    "io/files.py": "json's default= hook must raise TypeError (its protocol)",
    "io/atomic.py": "no free backup name beside a file is a file-system error (FileExistsError, "
                    "which the CLI reports as one)",
    "hardware/recorder.py": "json's default= hook must raise TypeError (its protocol)",
}

#: classes whose plot() annotation is not checked here (tests/reports/test_plot_methods.py still
#: checks at run time that they return a Figure)
PLOT_UNANNOTATED: dict[str, str] = {}

#: what a CLI sub-command module may import at its top: the standard library and these
CLI_LIGHT = ("relaytune", "relaytune.cli", "relaytune.cli._common", "relaytune.cli._registry",
             "relaytune.cli._identify_options", "relaytune.exceptions")
#: sub-commands allowed a heavy import at their top, and why (none: each imports in run())
CLI_UNCHECKED: dict[str, str] = {}


# ---- the rules ------------------------------------------------------------------------------

def _sources(root: Path) -> Iterator[tuple[str, ast.Module]]:
    for path in sorted(root.rglob("*.py")):
        yield path.relative_to(root).as_posix(), ast.parse(path.read_text(encoding="utf-8"))


def long_modules(root: Path, allowed: dict[str, str]) -> list[str]:
    """Modules over MAX_LINES lines that are not named in `allowed`."""
    out = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        n = len(path.read_text(encoding="utf-8").splitlines())
        if n > MAX_LINES and rel not in allowed:
            out.append(f"{rel}: {n} lines (split it: one concept per module)")
    return out


def relative_imports(root: Path) -> list[str]:
    """``from . import x`` anywhere (the package uses absolute imports only)."""
    return [f"{rel}:{node.lineno}: relative import" for rel, tree in _sources(root)
            for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.level]


_BUILTIN_EXCEPTIONS = frozenset(n for n, v in vars(builtins).items()
                                if isinstance(v, type) and issubclass(v, BaseException))
_OURS = frozenset(n for n, v in vars(relaytune.exceptions).items()
                  if isinstance(v, type) and issubclass(v, BaseException | Warning))


def foreign_exceptions(root: Path, allowed: dict[str, str]) -> list[str]:
    """Public exception classes not rooted in relaytune.exceptions, and raises of built-in classes.

    ``NotImplementedError`` (an abstract hook) and raises through an attribute such as
    ``argparse.ArgumentTypeError`` (argparse turns it into a usage error) are not ours to type.
    """
    out = []
    for rel, tree in _sources(root):
        if rel == "exceptions.py":
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                bases = [b.id for b in node.bases if isinstance(b, ast.Name)]
                if any(b in _BUILTIN_EXCEPTIONS for b in bases) and not any(b in _OURS for b in bases):
                    out.append(f"{rel}:{node.lineno}: class {node.name} derives from a built-in "
                               "exception only; derive from relaytune.exceptions")
            if isinstance(node, ast.Raise) and node.exc is not None and rel not in allowed:
                exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
                if (isinstance(exc, ast.Name) and exc.id in _BUILTIN_EXCEPTIONS
                        and exc.id != "NotImplementedError"):
                    out.append(f"{rel}:{node.lineno}: raises built-in {exc.id}; raise a "
                               "relaytune.exceptions class (they also derive from the built-in)")
    return out


def plots_not_returning_figure(root: Path, skip: dict[str, str]) -> list[str]:
    """``plot`` methods whose return annotation is not a matplotlib Figure."""
    out = []
    for rel, tree in _sources(root):
        if rel in skip:
            continue
        for cls in (n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)):
            for fn in cls.body:
                if isinstance(fn, ast.FunctionDef) and fn.name == "plot":
                    ann = ast.unparse(fn.returns) if fn.returns else "nothing"
                    if ann.rpartition(".")[2].strip("'\"") != "Figure":
                        out.append(f"{rel}:{fn.lineno}: {cls.name}.plot is annotated {ann}, "
                                   "not Figure")
    return out


def silenced_type_checks(pyproject: Path) -> list[str]:
    """mypy overrides that hide a module's errors or skip the bodies of its functions."""
    config = tomllib.loads(pyproject.read_text(encoding="utf-8")).get("tool", {}).get("mypy", {})
    out = []
    for override in config.get("overrides", []):
        modules = override.get("module", [])
        modules = [modules] if isinstance(modules, str) else modules
        if override.get("ignore_errors") or override.get("check_untyped_defs") is False:
            out += [f"{pyproject.name}: {m} is not type-checked" for m in modules]
    return out


def public_functions(module: types.ModuleType) -> dict[str, types.FunctionType]:
    """The functions `module` exports in ``__all__``."""
    return {n: getattr(module, n) for n in getattr(module, "__all__", ())
            if inspect.isfunction(getattr(module, n))}


def non_verb_functions(functions: dict[str, types.FunctionType], allowed: dict[str, str]) -> list[str]:
    """Exported functions whose name is not ``verb_noun`` (and is not named in `allowed`)."""
    return [f"{f.__module__}.{n}: not verb_noun (start with one of the verbs, e.g. simulate_, "
            "measure_, identify_, tune_)" for n, f in sorted(functions.items())
            if n.partition("_")[0] not in VERBS and n not in allowed]


def tuple_returns(functions: dict[str, types.FunctionType], allowed: dict[str, str]) -> list[str]:
    """Exported functions annotated to return a fixed-size bare tuple (a record without names).

    ``tuple[X, ...]`` is a collection, not a record, and stays.
    """
    out = []
    for n, f in sorted(functions.items()):
        ann = str(inspect.signature(f, eval_str=False).return_annotation)
        if ann.startswith(("tuple[", "Tuple[", "typing.Tuple[")) and not ann.endswith(", ...]") and n not in allowed:
            out.append(f"{f.__module__}.{n} returns {ann}: return a NamedTuple or frozen dataclass")
    return out


def undocumented_parameters(functions: dict[str, types.FunctionType]) -> list[str]:
    """Functions whose numpydoc Parameters section and signature name different parameters.

    A function without a Parameters section is not checked here (a summary-only docstring is
    allowed for a function whose arguments its summary names).
    """
    from numpydoc.docscrape import FunctionDoc

    out = []
    for n, f in sorted(functions.items()):
        section = FunctionDoc(f)["Parameters"]
        if not section:
            continue
        documented = {name.strip().lstrip("*") for entry in section for name in entry.name.split(",")}
        actual = set(inspect.signature(f).parameters)
        if documented != actual:
            out.append(f"{f.__module__}.{n}: undocumented {sorted(actual - documented)}, "
                       f"documented but absent {sorted(documented - actual)}")
    return out


_HEAVY = ("numpy", "scipy", "pandas", "numba", "sklearn", "matplotlib", "xgboost", "control",
          "skops", "serial", "dask", "distributed")

_PROBE = """
import json, sys
before = set(sys.modules)
import {module}
print(json.dumps(sorted(set(sys.modules) - before)))
"""


def heavy_imports_at_start(module: str, light: tuple[str, ...], *, path: str | None = None) -> list[str]:
    """What importing `module` (a CLI sub-command) loads beyond the stdlib and `light` modules."""
    env = dict(os.environ)
    if path is not None:
        env["PYTHONPATH"] = os.pathsep.join([path, env.get("PYTHONPATH", "")])
    proc = subprocess.run([sys.executable, "-c", _PROBE.format(module=module)], env=env,
                          capture_output=True, text=True, check=False, timeout=120)
    assert proc.returncode == 0, proc.stderr
    loaded = json.loads(proc.stdout)
    roots = set()
    for m in loaded:
        parts = m.split(".")
        if parts[0] in _HEAVY:
            roots.add(parts[0])
        elif parts[0] == "relaytune" and m not in light and m != module:
            roots.add(m if parts[1:2] == ["cli"] else ".".join(parts[:2]))
    return [f"{module}: importing it loads {m} (import that inside run())" for m in sorted(roots)]


def _packages() -> Iterator[types.ModuleType]:
    yield relaytune
    for info in pkgutil.walk_packages(relaytune.__path__, "relaytune."):
        if info.ispkg:
            try:
                yield importlib.import_module(info.name)
            except ImportError:  # an optional extra that is not installed: its names go unchecked
                continue


def _all_public_functions() -> dict[str, types.FunctionType]:
    found: dict[str, types.FunctionType] = {}
    for pkg in _packages():
        found.update(public_functions(pkg))
    return found


# ---- the package keeps them -----------------------------------------------------------------

def test_no_module_over_the_line_limit():
    assert long_modules(SRC, LONG_MODULES) == []


def test_absolute_imports_only():
    assert relative_imports(SRC) == []


def test_one_exception_hierarchy():
    assert foreign_exceptions(SRC, BUILTIN_RAISES) == []


def test_plot_methods_are_annotated_to_return_a_figure():
    assert plots_not_returning_figure(SRC, PLOT_UNANNOTATED) == []


def test_public_functions_are_verb_noun():
    assert non_verb_functions(_all_public_functions(), NOUN_FUNCTIONS) == []


def test_the_type_checker_checks_every_module():
    """`make lint` runs mypy on src/; no override may hide a module's errors from it."""
    assert silenced_type_checks(SRC.parents[1] / "pyproject.toml") == []


def test_documented_parameters_match_signatures():
    assert undocumented_parameters(_all_public_functions()) == []


def test_no_public_function_returns_a_bare_tuple():
    assert tuple_returns(_all_public_functions(), TUPLE_RETURNS) == []


@pytest.mark.parametrize("module", [
    pytest.param(m, marks=[pytest.mark.xfail(strict=True, reason=CLI_UNCHECKED[m])] if m in CLI_UNCHECKED else [])
    for m in sorted(c.module for c in COMMANDS.values())])
def test_cli_command_imports_nothing_heavy_at_start(module):
    """``relaytune COMMAND --help`` stays fast: a strict xfail here fails once it passes."""
    assert heavy_imports_at_start(module, CLI_LIGHT) == []


def test_exemptions_are_still_needed():
    """Every exemption names something that still breaks its rule (the lists only shrink)."""
    assert set(LONG_MODULES) <= {line.partition(":")[0] for line in long_modules(SRC, {})}
    found = _all_public_functions()
    assert set(NOUN_FUNCTIONS) <= set(found) - {n for n in found if n.partition("_")[0] in VERBS}
    tuples = {line.split(" ")[0].rpartition(".")[2] for line in tuple_returns(found, {})}
    assert set(TUPLE_RETURNS) <= tuples
    raises = {line.partition(":")[0] for line in foreign_exceptions(SRC, {})}
    assert set(BUILTIN_RAISES) <= raises
    plots = {line.partition(":")[0] for line in plots_not_returning_figure(SRC, {})}
    assert set(PLOT_UNANNOTATED) <= plots
    commands = {c.module for c in COMMANDS.values()}
    assert set(CLI_UNCHECKED) <= commands


# ---- and each rule can fail -----------------------------------------------------------------

BAD = {
    "long": ("big.py", "x = 1\n" * (MAX_LINES + 1)),
    "relative": ("rel.py", "from . import sibling\n"),
    "exception class": ("exc.py", "class BadError(ValueError):\n    pass\n"),
    "builtin raise": ("raise_.py", "def f():\n    raise ValueError('no')\n"),
    "plot": ("res.py", "class Result:\n    def plot(self, ax=None) -> 'Axes':\n        return ax\n"),
    "verb": ("sample_api.py", "__all__ = ['period_of']\ndef period_of(x):\n    return x\n"),
    "tuple": ("sample_api.py", ("__all__ = ['measure_pair']\n"
                               "def measure_pair(x) -> tuple[float, float]:\n    return x, x\n")),
    "cli": ("sample_cmd.py", "import argparse\nimport numpy\n\ndef run(args):\n    return 0\n"),
    "mypy": ("pyproject.toml", ("[[tool.mypy.overrides]]\nmodule = ['relaytune.io.*']\n"
                                "ignore_errors = true\n")),
    "parameters": ("sample_api.py", ("__all__ = ['measure_gap']\n"
                                    "def measure_gap(x, y):\n    \"\"\"Gap.\n\n    Parameters\n    ----------\n"
                                    "    x : float\n        First.\n    \"\"\"\n    return x - y\n")),
}

GOOD = {
    "long": ("big.py", "x = 1\n" * MAX_LINES),
    "relative": ("rel.py", "from relaytune import exceptions\n"),
    "exception class": ("exc.py", ("from relaytune.exceptions import InvalidDataError\n"
                                  "class GoodError(InvalidDataError):\n    pass\n")),
    "builtin raise": ("raise_.py", ("from relaytune.exceptions import InvalidParameterError\n"
                                   "def f():\n    raise InvalidParameterError('no')\n")),
    "plot": ("res.py", "class Result:\n    def plot(self, ax=None) -> Figure:\n        return ax\n"),
    "verb": ("sample_api.py", "__all__ = ['measure_period']\ndef measure_period(x):\n    return x\n"),
    "tuple": ("sample_api.py", ("__all__ = ['measure_all']\n"
                               "def measure_all(x) -> tuple[float, ...]:\n    return x, x\n")),
    "cli": ("sample_cmd.py", "import argparse\n\ndef run(args):\n    import numpy\n    return 0\n"),
    "mypy": ("pyproject.toml", ("[[tool.mypy.overrides]]\nmodule = ['relaytune._engine.loop']\n"
                                "disallow_untyped_defs = false\n")),
    "parameters": ("sample_api.py", ("__all__ = ['measure_gap']\n"
                                    "def measure_gap(x, y):\n    \"\"\"Gap.\n\n    Parameters\n    ----------\n"
                                    "    x, y : float\n        The two values.\n    \"\"\"\n"
                                    "    return x - y\n")),
}


def _check(rule: str, root: Path, name: str) -> list[str]:
    if rule == "long":
        return long_modules(root, {})
    if rule == "relative":
        return relative_imports(root)
    if rule in ("exception class", "builtin raise"):
        return foreign_exceptions(root, {})
    if rule == "plot":
        return plots_not_returning_figure(root, {})
    if rule == "mypy":
        return silenced_type_checks(root / name)
    if rule == "cli":
        return heavy_imports_at_start(Path(name).stem, CLI_LIGHT, path=str(root))
    sys.path.insert(0, str(root))
    try:
        module = importlib.import_module(Path(name).stem)
    finally:
        sys.path.remove(str(root))
        sys.modules.pop(Path(name).stem, None)
    funcs = public_functions(module)
    if rule == "parameters":
        return undocumented_parameters(funcs)
    return non_verb_functions(funcs, {}) if rule == "verb" else tuple_returns(funcs, {})


@pytest.mark.parametrize("rule", sorted(BAD))
def test_rule_catches_a_bad_sample(rule, tmp_path):
    name, text = BAD[rule]
    (tmp_path / name).write_text(text)
    found = _check(rule, tmp_path, name)
    assert len(found) == 1, found
    assert found[0].startswith(Path(name).stem) or found[0].startswith(name)


@pytest.mark.parametrize("rule", sorted(GOOD))
def test_rule_passes_a_good_sample(rule, tmp_path):
    name, text = GOOD[rule]
    (tmp_path / name).write_text(text)
    assert _check(rule, tmp_path, name) == []
