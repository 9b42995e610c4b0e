"""Which model the kernels package is compiled with: LABORATORY False in swarm.kernels (the bulk
model of SPEC section 1); swarm.kernels_laboratory, the same package loaded again with the
laboratory's terms in (the beads' magnetic factors, the wall), replaces this module by one
with LABORATORY True (swarm.kernels.laboratory)."""

LABORATORY = False
