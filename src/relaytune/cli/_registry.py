"""The sub-commands of ``relaytune``: one home for their names, modules and one-line help.

Nothing here imports a command's implementation: ``relaytune --help`` lists the
commands from this table alone, and only the module of the command being run
is imported (its heavy dependencies inside its ``run``).
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["COMMANDS", "Command", "summary"]


class Command(NamedTuple):
    """A sub-command: the module that implements it and its one-line help."""

    module: str
    summary: str


#: sub-command name -> implementation; the order is the order of ``relaytune --help``
COMMANDS: dict[str, Command] = {
    "simulate": Command("relaytune.cli.simulate",
                        "simulate a relay experiment and write t,u,y to CSV"),
    "import-scope": Command("relaytune.cli.import_scope",
                            "convert an oscilloscope CSV export into a relay-experiment CSV"),
    "identify": Command("relaytune.cli.identify",
                        "identify an FOPDT/SOPDT/... model from a relay experiment"),
    "tune": Command("relaytune.cli.tune", "tune a PI/PID controller for an identified model"),
    "report": Command("relaytune.cli.report",
                      "analyse a relay experiment and write a self-contained HTML report"),
    "demo": Command("relaytune.cli.demo",
                    "run the whole pipeline on the reference rig and write a report"),
    "examples": Command("relaytune.cli.examples",
                        "reproduce the reference's Examples 1-4 (eqs. 6.2-6.10)"),
    "dataset": Command("relaytune.cli.dataset",
                       "simulate a dataset of relay experiments for the ML models"),
    "train": Command("relaytune.cli.train", "train the ML identification models on a dataset"),
    "spice": Command("relaytune.cli.spice",
                     "simulate the reference relay rig in ngspice and write t,u,y to CSV"),
    "acquire": Command("relaytune.cli.acquire",
                       "run a relay test on a rig over a serial port and record it"),
    "emulate": Command("relaytune.cli.emulate",
                       "emulate a rig on a pseudo-terminal (no hardware needed)"),
    "warmup": Command("relaytune.cli.warmup",
                      "compile the simulation kernels ahead (once per install)"),
}


def summary(name: str) -> str:
    """The one-line help of sub-command `name`.

    Examples
    --------
    >>> summary("tune")
    'tune a PI/PID controller for an identified model'
    """
    return COMMANDS[name].summary
