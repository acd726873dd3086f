"""A stand-in for a physical test rig, outside dfid: play a drive CSV through the bundled suspension FMU.

    python play_suspension.py FMU DRIVE.csv RESPONSE.csv

fmpy's own FMU2Slave, stepped by hand (set the input of row k, read the output at t_k, step):
nothing of dfid is imported, as a test controller would know nothing of it.
"""

import sys

import fmpy
import fmpy.fmi2
import numpy as np
import pandas as pd


def main(fmu_path, drive_csv, response_csv):
    drive = pd.read_csv(drive_csv)
    t = drive["time"].to_numpy()
    h = float(t[1] - t[0])
    md = fmpy.read_model_description(fmu_path)
    refs = {v.name: v.valueReference for v in md.modelVariables}
    fmu = fmpy.fmi2.FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(fmu_path),
                              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="rig")
    fmu.instantiate()
    fmu.setupExperiment(startTime=float(t[0]))
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    u = drive["F"].to_numpy()
    y = np.empty(len(u))
    for k in range(len(u)):
        fmu.setReal([refs["F"]], [u[k]])
        y[k] = fmu.getReal([refs["y"]])[0]
        fmu.doStep(float(t[0]) + k * h, h)
    fmu.terminate()
    pd.DataFrame({"time": t, "y": y}).to_csv(response_csv, index=False, float_format="%.17g")


if __name__ == "__main__":
    main(*sys.argv[1:4])
