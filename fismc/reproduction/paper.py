"""The paper's published numbers that our runs are compared with (conventions §6)."""

from ..analysis.metrics import Table3Row

__all__ = ["PAPER_TABLE3"]

#: Table 3 of the paper (conventions §6): metres, E_d in rad/s² (conventions §2).
PAPER_TABLE3 = {
    1: Table3Row(0.0123, 0.0068, 0.0236, 0.0275, 0.0079),
    2: Table3Row(0.0124, 0.0069, 0.0237, 0.0276, None),
    3: Table3Row(0.0124, 0.0141, 0.0227, 0.0295, 0.5815),
    4: Table3Row(0.0129, 0.0102, 0.0251, 0.0300, 0.0974),
    5: Table3Row(0.0123, 0.0069, 0.0231, 0.0270, 0.0949),
}
