"""Code generation, compilation, the on-disk cache and the ctypes binding of the model."""
