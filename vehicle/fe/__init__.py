"""leafspring.vehicle.fe: the FE spring coupled to the ride, the one place where the vehicle runs the FE.

Owns the FE-in-the-loop ride (:mod:`~leafspring.vehicle.fe.loop`: ``FESpring``, one FE spring per axle advanced
with the wagon, its worker pool and the ride's files), the FE spring driven by a prescribed deflection history
(:mod:`~leafspring.vehicle.fe.history`: ``fe_history``) and the options of ``leafspring ride --fe-spring``
(:mod:`~leafspring.vehicle.fe.commands`).

May import: the FE (:mod:`leafspring.fem` up to its rig protocols), the wagon side of :mod:`leafspring.vehicle`
(model, ride, track, comfort, outputs) and leafspring's core; the hysteretic element does not import it.
"""
