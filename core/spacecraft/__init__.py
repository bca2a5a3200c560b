"""ggopt.core.spacecraft: the spacecraft model.

A description (:mod:`.description`, the TOML tree of bodies, hinges and parameters), its
exact linearization (:mod:`.multibody`, :mod:`.linear`, recorded on a :mod:`.tape`), the
second-order systems it yields (:mod:`.system`), the design parameters (:mod:`.params`) and
the paper's Eqs. 26-27 (:mod:`.model`, the test oracle; the paper's tree is configs/presets/*.toml).
"""
