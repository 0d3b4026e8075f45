"""The model as CasADi expressions (DESIGN.md): one source for the blocks, the compiled
library and the FMUs."""
