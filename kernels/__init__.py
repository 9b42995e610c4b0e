"""Warp device code of swarm (installed as swarm.kernels). All arithmetic is float64.

Modules, each importing only those above it: model (the swimmer), field (the field table),
structs (the run kernels' inputs and the one declaration of their outputs), integrator
(method, controls, integration state, status codes, step-size controller, norms), phases
(the phase table of the run kernels' machines, plain Python), machine (the phases' codes, the
record a run keeps between two evaluations), esdirk
and rosenbrock (one step of each kind of method), periodic (variational tracking and Newton
on the period map), driver (steps to a target time, samples), runs (the kernels)."""
