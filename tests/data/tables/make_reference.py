"""Reference numbers from OpenSim itself for tests/test_tables.py (needs `pip install opensim`; the suite
does not run this script, it reads the JSON file it writes).

What OpenSim reads from the example's tables (TimeSeriesTable), what Moco's TabOpLowPassFilter(6)
makes of referenceCoordinates.sto (which is not uniformly sampled, so OpenSim resamples it), what
TableUtilities::filterLowpass makes of a uniformly sampled table, the example's ground reaction
forces as OpenSim's ExternalLoads give them, and what OpenSim reads from the files spacetime wrote
(tests/data/tables/written.sto, written.mot and written_states.sto, see tests/test_tables.py).

    /work/venv-opensim/bin/python tests/data/tables/make_reference.py
"""

import json
import os
import pathlib
import tempfile

import numpy as np
import opensim

HERE = pathlib.Path(__file__).resolve().parent
DATA = HERE.parents[2] / "models" / "opensim"


def table_json(table) -> dict:
    labels = list(table.getColumnLabels())
    return {"labels": labels, "times": list(table.getIndependentColumn()),
            "values": [[table.getDependentColumnAtIndex(j)[i] for j in range(len(labels))]
                       for i in range(table.getNumRows())],
            "metadata": {key: table.getTableMetaDataAsString(key) for key in table.getTableMetaDataKeys()}}


def main():
    opensim.Logger.setLevelString("error")
    model = opensim.Model(str(DATA / "2D_gait.osim"))
    model.initSystem()
    out = {"opensim": opensim.GetVersionAndDate()}
    out["coordinates"] = table_json(opensim.TimeSeriesTable(str(DATA / "referenceCoordinates.sto")))
    out["grf_table"] = table_json(opensim.TimeSeriesTable(str(DATA / "referenceGRF.sto")))

    processor = opensim.TableProcessor(str(DATA / "referenceCoordinates.sto"))
    processor.append(opensim.TabOpLowPassFilter(6))
    filtered = processor.process(model)
    out["coordinates_filtered"] = table_json(filtered)
    # a table as OpenSim 4 writes it (STOFileAdapter: version=3, OpenSimVersion, DataType headers)
    opensim.STOFileAdapter.write(filtered, str(HERE / "opensim_written.sto"))

    # a uniformly sampled table (written here, read by both): the filter without resampling
    times = np.arange(60) * 0.01
    rows = [[t, np.sin(7 * t) + 0.3 * np.cos(40 * t), t ** 2 - 0.1 * np.sin(90 * t)] for t in times]
    lines = ["uniform", "version=1", f"nRows={len(rows)}", "nColumns=3", "inDegrees=no", "endheader", "time\ta\tb"]
    lines += ["\t".join(f"{x:.17g}" for x in row) for row in rows]
    (HERE / "uniform.sto").write_text("\n".join(lines) + "\n")
    uniform = opensim.TimeSeriesTable(str(HERE / "uniform.sto"))
    opensim.TableUtilities.filterLowpass(uniform, 10.0, True)
    out["uniform_filtered_padded"] = table_json(uniform)

    # ExternalForce builds its functions of time when connected to a model
    loads = opensim.ExternalLoads(str(DATA / "referenceGRF.xml"), True)
    loaded = opensim.Model(str(DATA / "2D_gait.osim"))
    names = [loads.get(i).getName() for i in range(loads.getSize())]
    loaded.addModelComponent(loads)
    loaded.initSystem()
    grf_times = list(opensim.TimeSeriesTable(str(DATA / "referenceGRF.sto")).getIndependentColumn())
    out["external_loads"] = {}
    for name in names:
        force = loads.get(name)
        entry = {"body": force.get_applied_to_body(), "force_frame": force.get_force_expressed_in_body(),
                 "point_frame": force.get_point_expressed_in_body(), "force": [], "point": [], "torque": []}
        for t in grf_times:
            for part, getter in (("force", force.getForceAtTime), ("point", force.getPointAtTime),
                                 ("torque", force.getTorqueAtTime)):
                value = getter(t)
                entry[part].append([value.get(k) for k in range(3)])
        out["external_loads"][name] = entry

    # MocoTrack as example2DWalking sets it up (filtered, speeds from the spline's derivative): the
    # states it tracks (it writes them on initialize) and its goal's splines at a 24-interval mesh
    # with midpoints
    with tempfile.TemporaryDirectory() as folder:
        here = os.getcwd()
        os.chdir(folder)
        try:
            track = opensim.MocoTrack()
            track.setName("gaitTracking")
            processor = opensim.TableProcessor(str(DATA / "referenceCoordinates.sto"))
            processor.append(opensim.TabOpLowPassFilter(6))
            track.setModel(opensim.ModelProcessor(str(DATA / "2D_gait.osim")))
            track.setStatesReference(processor)
            track.set_allow_unused_references(True)
            track.set_track_reference_position_derivatives(True)
            track.set_initial_time(0.0)
            track.set_final_time(0.470089)
            track.initialize()
            tracked = opensim.TimeSeriesTable("gaitTracking_tracked_states.sto")
        finally:
            os.chdir(here)
    out["moco_tracked_states"] = table_json(tracked)
    splines = opensim.GCVSplineSet(tracked)
    mesh = np.linspace(0.0, 0.470089, 49)
    out["moco_reference_at_mesh"] = {
        "times": mesh.tolist(), "labels": [splines.get(j).getName() for j in range(splines.getSize())],
        "values": [[splines.get(j).calcValue(opensim.Vector([float(t)])) for j in range(splines.getSize())]
                   for t in mesh]}

    path = HERE / "written_states.sto"
    if path.is_file():
        states = opensim.StatesTrajectory.createFromStatesTable(model, opensim.TimeSeriesTable(str(path)), True)
        coordinates = model.getCoordinateSet()
        names = [coordinates.get(i).getName() for i in range(coordinates.getSize())]
        recorded = {"values": {n: [] for n in names}, "speeds": {n: [] for n in names}}
        for i in range(states.getSize()):
            state = states.get(i)
            for n in names:
                recorded["values"][n].append(coordinates.get(n).getValue(state))
                recorded["speeds"][n].append(coordinates.get(n).getSpeedValue(state))
        out["written_states.sto:states"] = recorded

    for name in ("written.sto", "written.mot"):
        path = HERE / name
        if path.is_file():
            out[name] = table_json(opensim.TimeSeriesTable(str(path)))
            if name.endswith(".mot"):
                converted = opensim.TableProcessor(str(path)).processAndConvertToRadians(model)
                out[name + ":radians"] = table_json(converted)
    (HERE / "tables.reference.json").write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
