"""Run by pvbatch (tests/test_run_outputs.sh): opens a run's run.xmf with ParaView's own XDMF
reader and prints what ParaView sees, for the shell test to compare with the run:
    TIMES t1 t2 ...      the snapshot times
    POINTS n             points at the last time
    ARRAYS name:components ...
    VELOCITY_MAX_ABS x   the largest |v| component at the last time, from ParaView's range
    usage: pvbatch --force-offscreen-rendering xdmf_check.py RUN_DIR/run.xmf"""
import sys

from paraview import simple, servermanager

reader = simple.XDMFReader(FileNames=[sys.argv[1]])
reader.UpdatePipelineInformation()
times = list(reader.TimestepValues) if hasattr(reader.TimestepValues, "__len__") else [reader.TimestepValues]
print("TIMES " + " ".join("%.10g" % t for t in times))
reader.UpdatePipeline(times[-1])
data = servermanager.Fetch(reader)
block = data.GetBlock(0) if data.IsA("vtkMultiBlockDataSet") else data
print("POINTS %d" % block.GetNumberOfPoints())
pd = block.GetPointData()
print("ARRAYS " + " ".join("%s:%d" % (pd.GetArrayName(i), pd.GetArray(i).GetNumberOfComponents())
                           for i in range(pd.GetNumberOfArrays())))
v = pd.GetArray("v")
print("VELOCITY_MAX_ABS %.10g" % max(max(abs(a) for a in v.GetRange(c)) for c in range(3)))
