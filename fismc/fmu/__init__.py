"""FMI co-simulation: blocks leave as FMUs, FMUs come in as blocks, and a master runs both."""

from .block import CoSimFmu, FmuError, FmuEvent, FmuSystem, fmu_block, read_fmu
from .blocks import EXPORTABLE, build_block
from .cosim import BlockComponent, Stop, TableComponent, cosimulate, group, split
from .export import export_fmu
from .ssp import SspError, export_ssp, fmpy_master, read_ssp, unprefixed

__all__ = [
    "export_fmu",
    "export_ssp",
    "read_ssp",
    "SspError",
    "fmpy_master",
    "unprefixed",
    "fmu_block",
    "CoSimFmu",
    "FmuError",
    "FmuEvent",
    "FmuSystem",
    "read_fmu",
    "EXPORTABLE",
    "build_block",
    "BlockComponent",
    "TableComponent",
    "Stop",
    "cosimulate",
    "group",
    "split",
]
