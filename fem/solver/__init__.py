"""leafspring.fem.solver: the explicit corotational beam solver, which knows nothing of springs.

Owns the beam element kernels (:mod:`~leafspring.fem.solver.beam`), the solver's model of plain arrays and its
stable step (:mod:`~leafspring.fem.solver.model`), the explicit central-difference integrator with its energy
bookkeeping (:mod:`~leafspring.fem.solver.explicit`) and dynamic relaxation on the same loop
(:mod:`~leafspring.fem.solver.relaxation`).

May import: numpy, numba, leafspring's core and :mod:`leafspring.contact` (the contact kernels the step calls);
not the spring description, the mesh or the rig. A model reaches it as arrays (``Model``, ``ContactSet``).
"""
