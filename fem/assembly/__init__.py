"""leafspring.fem.assembly: from a spring description to the solver's model.

Owns the beam meshes (:mod:`~leafspring.fem.assembly.mesh`: the symmetric half model;
:mod:`~leafspring.fem.assembly.fullmesh`: a whole spring with its own supports), the settings every FE run
takes and the assembly it returns (:mod:`~leafspring.fem.assembly.settings`), and the assembly of mesh,
masses, boundary conditions and contact pairs into a :class:`~leafspring.fem.solver.model.Model`
(:mod:`~leafspring.fem.assembly.assemble`, which hands a whole spring to
:mod:`~leafspring.fem.assembly.assemble_full`).

May import: the spring description (:mod:`leafspring.fem.spring`), the solver's model
(:mod:`leafspring.fem.solver`), :mod:`leafspring.contact` and leafspring's core; not the rig protocols.
"""
