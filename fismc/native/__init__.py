"""Code generation, compilation, the on-disk cache and the cffi binding of the model."""
