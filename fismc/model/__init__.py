"""The model as CasADi expressions: one source for the blocks, the compiled
library and the FMUs."""
