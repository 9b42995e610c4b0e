"""The swimmer's physics declared once (SPEC section 1 and the laboratory's terms).

`declaration` states every term of the model as a sympy expression: the FENE spring and
dipole pair forces (the dipole scaled by the beads' magnetic factors), the bulk mobility
expanded in inverse distances, the no-slip wall's Rotne-Prager-Blake image terms, the
collapsed start. `codegen` derives code from it: the Warp functions of kernels/terms.py
(values with their derivatives, for the kernels' rates and Jacobian) and the array-generic
functions of swarm/physics/terms.py (numpy or jax.numpy, the host reference). Both files are
generated and checked in; tests/test_model_declaration.py regenerates them and fails on any
difference. `python -m swarm.physics.codegen` rewrites them after a change of the
declaration.
"""
