"""leafspring.gap: diagnosis of the sim-to-real gap between rig campaigns and the model.

Its modules, lowest first (README, "Architecture"; ``gap/README.md`` for the method): ``campaign`` (the rig-data
format, impact-record identification), ``features`` (what a record measures), ``surrogate`` and ``effects``
(the fast virtual rig and the unmodelled effects), ``model`` and ``budget`` (the FE virtual rig and its record
cache, the model-form budget), ``synth`` and ``reference`` (campaigns made by the model or a reference code),
``predict``, ``fit``, ``localize``, ``verdict`` and ``diagnose`` (the diagnosis), ``report`` and ``commands``.
The package may import the FE up to its rig protocols (``leafspring.fem.rig``, the spring description, the
record metrics) and leafspring's core, never the ride.
"""
