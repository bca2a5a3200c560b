"""ggopt.core.environment: the orbit and what acts on the spacecraft there.

Solar radiation pressure (:mod:`.radiation`), the solar torque, shadow and pointing
analyses (:mod:`.solar`), the physical scale of a design (:mod:`.physical`) and the
engineer's units of its figures (:mod:`.units`).
"""
