"""ggopt.core.analysis: what is computed from a spacecraft's equations.

Modes and damping (:mod:`.modal`), the batched evaluation (:mod:`.evaluate`), the forced
pitch response (:mod:`.forced`), nonlinear simulation (:mod:`.simulate`) and the
elliptic-orbit Floquet analysis (:mod:`.floquet`).
"""
