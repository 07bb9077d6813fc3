"""leafspring.fem.metrics: what a rig record measures, on simulated and measured records alike.

Owns the loop metrics (:mod:`~leafspring.fem.metrics.loops`: cycles, steadiness, dynamic stiffness S = F0/x0,
loop energy E, damping D = E/(F0 x0), stuck stiffness, the rig's force-channel filter) and the free-decay
identification (:mod:`~leafspring.fem.metrics.decay`: natural frequency and damping ratio).

May import: numpy, scipy and leafspring's core (``leafspring.io``, ``leafspring.constants``), nothing of the FE:
the diagnosis (``leafspring.gap``) runs these on measured data without loading the solver.
"""
