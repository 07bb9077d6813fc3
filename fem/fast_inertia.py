"""The inertia scales of leafspring's fast settings: the sweep's points up to 5 Hz (``leafspring sweep``) and the
FE spring's fast settings (``vehicle.fe.loop.FE_FAST``, ``ride --fe-spring --fe-fast``) raise the inertias that
set the explicit step by these factors (``fem.rig.cyclic.selectively_scaled``), the vertical masses and momentum
left physical. No imports: the command line reads them when it starts.

* the leaves' horizontal (ux) masses x 8: their axial modes (several kHz) set the step first;
* the rotary inertias x 4 and each element's relative transverse motion x (1 + 4) (a mass coupling of the element's
  two vertical DOFs, ``fem.solver.model.transverse_coupling``): the elements' rotary and shear modes, which set the
  step once the axial ones are slowed.

With all three the default mesh's assembled stable step is 10.6 us against 3.75 us unscaled and 5.65 us with the ux
masses x 4 alone (``benchmarks/results/step_limits.md``).
"""

HORIZONTAL_MASS_SCALE = 8.0
ROTARY_MASS_SCALE = 4.0
TRANSVERSE_MASS_SCALE = 4.0
