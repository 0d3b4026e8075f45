"""Code generation, compilation, the on-disk cache and the call kernel of the model."""
