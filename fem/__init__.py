"""leafspring.fem: the leaf spring on the rig, from its spring file to its stiffness and damping surfaces.

Sub-packages by layer, lowest first; a module imports from its own layer and those below, never from one above
(README, "Architecture"; ``tests/test_import_graph.py``):

* :mod:`~leafspring.fem.spring` -- the spring description: spring files, their schema, leaf shapes, the
  ``[damping]`` table (read by the FE, the diagnosis and the CalculiX deck alike);
* :mod:`~leafspring.fem.metrics` -- loop and decay metrics of any record, simulated or measured;
* :mod:`~leafspring.fem.solver` -- beam kernels, the solver's model, explicit integration, dynamic relaxation
  (arrays in, arrays out; no springs);
* :mod:`~leafspring.fem.assembly` -- meshes, solver settings, a spring assembled into the solver's model;
* :mod:`~leafspring.fem.rig` -- the rig protocols (preload, static, cyclic, impact) and their public face;
* :mod:`~leafspring.fem.surfaces` -- the sweep, the S/D surfaces and their reader;
* ``commands`` and ``sweep_commands`` -- the FE subcommands, on top.
"""
