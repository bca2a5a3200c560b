"""ggopt.cli: the thin click layer over the library (ggopt.core, ggopt.optimizers)."""
