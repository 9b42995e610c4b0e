"""Warp device code of swarm (installed as swarm.kernels): the model, the field table,
the generic ESDIRK stepper and the per-swimmer run kernels. All arithmetic is float64."""
