"""leafspring.vehicle: rail irregularity, 6-DOF wagon model, STFT coupling to the spring surfaces, ride.

Modules
-------
track      PSD of paper eq. 4 with Frýba's Omega1 = 0.0233, Omega2 = 0.131 cycles/m (the paper's text
           swaps them), classes of Table 1, realisations (eqs. 5-8), the 1 - cos bump (Fig. 20)
bondgraph  a small linear bond-graph kernel: I, C, R, Se, Sf, TF, 0/1 junctions, SCAP, state equations
model      the 6-DOF wagon (Table 2) as a bond graph; per axle two springs in parallel (2 k1, 2 c1)
tracker    amplitude and dominant frequency of each axle's spring deflection by STFT -> k1, c1
ride       fixed-step RK4 ride simulation (linear / nonlinear) and its summary (RMS, max, Wz)
comfort    Sperling's ride index Wz (spectral and RMS forms) of an acceleration record
outputs    a ride's files: ride.csv, k1c1.csv, track.csv, summary.json (figures through plots)
plots      the figures of the track, ride and ride-study commands
study      speeds x classes x modes on worker processes
commands   the ``track``, ``ride`` and ``ride-study`` CLI subcommands
examples   hand-made surfaces.csv files for tests and demonstrations (not FE results)

Sub-packages
------------
element    the hysteretic spring element (Iwan model): identification from FE cyclic tests, element.toml, its
           ride, its FMU and ``leafspring element`` / ``export-fmu``
fe         the FE spring coupled to the ride: the FE-in-the-loop ride, the FE driven by a deflection history,
           the ``ride --fe-spring`` options

Of the FE, the wagon modules read only the surfaces (``leafspring.fem.surfaces``); the two sub-packages are
where the ride meets the spring model. Nothing here imports the diagnosis (``leafspring.gap``), nor the diagnosis
anything here (``tests/test_import_graph.py``, PROMISES).
"""
