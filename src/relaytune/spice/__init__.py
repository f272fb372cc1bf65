"""The reference relay rig as an ngspice circuit twin (a simulator, not hardware), and rig-like datasets.

============================================  =============================================
:class:`CircuitParameters`                    components and op-amp models of the rig (Ch. 4)
:func:`netlist_text`, :func:`write_netlist`   the ngspice netlist
:func:`run_spice`                             simulate the rig in ngspice -> Recording
:func:`compare_with_simulation`               ngspice vs relaytune's simulator (non-idealities)
:func:`sweep_circuits`                        random rigs like the reference's 196 runs (5.1.1)
:func:`run_spice_batch`                       many runs in parallel processes
:func:`spice_table`                           the reference's columns H, A_p, T, T_1, D + parts
:func:`thesis_labels`                         the DF labels of Tables 5.1-5.2 for one cycle
:func:`compare_table_statistics`              ours vs the printed Tables 5.3-5.4
============================================  =============================================
"""

from relaytune.spice.netlist import CircuitParameters, netlist_text, write_netlist
from relaytune.spice.run import (
    SpiceTrace,
    compare_with_simulation,
    find_ngspice,
    parse_wrdata,
    run_spice,
)
from relaytune.spice.sweep import (
    THESIS_TABLE_STATISTICS,
    compare_table_statistics,
    run_spice_batch,
    spice_table,
    sweep_circuits,
    thesis_labels,
)

__all__ = [
    "THESIS_TABLE_STATISTICS",
    "CircuitParameters",
    "SpiceTrace",
    "compare_table_statistics",
    "compare_with_simulation",
    "find_ngspice",
    "netlist_text",
    "parse_wrdata",
    "run_spice",
    "run_spice_batch",
    "spice_table",
    "sweep_circuits",
    "thesis_labels",
    "write_netlist",
]
