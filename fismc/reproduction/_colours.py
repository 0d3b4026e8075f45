"""The colour of each case in every figure (no matplotlib here: importing it sets nothing)."""

__all__ = ["COLOURS"]

#: case number -> matplotlib colour.
COLOURS = {1: "tab:blue", 2: "tab:orange", 3: "tab:green", 4: "tab:purple", 5: "tab:red"}
