"""Drive an FMU of `leafspring export-fmu` through fmpy's FMU2Slave in a process of its own (tests/test_fmu.py).

usage: python fmu_drive.py FMU IN.npz OUT.npz

IN.npz: t (n,) communication points [s], q (n,) deflection [m], qd (n,) rate [m/s], params (json text:
{name: value} set in initialization mode). At each point the inputs are set, force and slider_work read (direct
feedthrough), then doStep to the next point. A doStep that fails is recorded (status) and the drive goes on.
OUT.npz: force, work (n,), status (n,) int (0 ok, else the fmi2Status of that doStep); the FMU is unzipped
beside OUT (folder unzipped/).

A process of its own, importing only numpy and fmpy, ending with os._exit after writing OUT: in a Python that
had also imported scipy (as leafspring does), the interpreter's exit after running a pythonfmu 0.7.0 FMU aborted
in about half the runs (glibc "corrupted double-linked list" in libgfortran's exit handler); with only numpy and
fmpy loaded the exits were clean. The results are checked by the tests, whatever the exit.
"""
import json
import os
import sys

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave


def main(fmu_path, inp, out):
    d = np.load(inp)
    t, q, qd = d["t"], d["q"], d["qd"]
    params = json.loads(str(d["params"]))
    md = read_model_description(fmu_path)
    vr = {v.name: (v.valueReference, v.type) for v in md.modelVariables}
    unzipped = extract(fmu_path, unzipdir=os.path.join(os.path.dirname(os.path.abspath(out)), "unzipped"))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="spring")
    fmu.instantiate()
    fmu.setupExperiment(startTime=float(t[0]))
    fmu.enterInitializationMode()
    for name, value in params.items():
        ref, typ = vr[name]
        {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean}[typ]([ref], [value])
    fmu.exitInitializationMode()
    n = t.size
    force, work, status = np.empty(n), np.empty(n), np.zeros(n, dtype=int)
    iq, iqd, iF, iW = vr["deflection"][0], vr["deflection_rate"][0], vr["force"][0], vr["slider_work"][0]
    for i in range(n):
        fmu.setReal([iq, iqd], [float(q[i]), float(qd[i])])
        force[i], work[i] = fmu.getReal([iF, iW])
        h = float(t[i + 1] - t[i]) if i + 1 < n else float(t[1] - t[0])
        try:
            fmu.doStep(currentCommunicationPoint=float(t[i]), communicationStepSize=h)
        except FMICallException as exc:
            status[i] = exc.status
    fmu.terminate()
    np.savez(out, force=force, work=work, status=status)


if __name__ == "__main__":
    main(*sys.argv[1:4])
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
