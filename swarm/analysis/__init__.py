"""Analyses of the paper (Figs. 2 to 4): why a design swims, not only how fast.

- `bifurcation`: two-sphere equilibria, stability and saddle-node bifurcations (SPEC section 6).
- `phase`: displacement per cycle over a (c1/c2, l1/l2) grid, one batch, with the dynamical regimes.
- `curvature`: the configuration-space curvature f (SPEC section 7) by jax autodiff, and its
  area integral over a loop (equal to the displacement per cycle).
- `loops`: periodic cycles of swimmers, densely sampled; `figures`: PNGs; `record`: rerun recordings.

    from swarm.analysis import bifurcation, phase_diagram
    bifurcation.saddle_nodes(0.75).collapse      # SaddleNode(r=0.767..., beta=0.298...)
    pd = phase_diagram(32)                       # 32 x 32 swimmers, quasi-static triangle
    pd.extremum("max")

The submodules that need jax (curvature) or matplotlib (figures) load on first use.
"""

from . import bifurcation
from .bifurcation import Bifurcations, Equilibrium, SaddleNode, equilibria, minima, saddle_nodes
from .loops import DEFAULT_LOOP_SWIMMERS, Cycles, periodic_cycles, quasi_static_field, refine_cycles
from .phase import REGIMES, PhaseDiagram, phase_diagram

__all__ = ["Bifurcations", "Cycles", "DEFAULT_LOOP_SWIMMERS", "Equilibrium", "PhaseDiagram", "REGIMES",
           "SaddleNode", "bifurcation", "equilibria", "minima", "periodic_cycles", "phase_diagram",
           "quasi_static_field", "refine_cycles", "saddle_nodes"]
