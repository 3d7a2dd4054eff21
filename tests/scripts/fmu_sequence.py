"""fmpy.simulate_fmu of several FMUs one after another in one fresh host process.

Usage: python fmu_sequence.py [--change-host-ballplate] FMU [FMU ...]
Each FMU runs 0.05 s at 1 ms with no start value set (its own defaults). With
--change-host-ballplate the host first imports its own ballplate and breaks it (a plant step
that raises, a changed default), as an edited checkout or another version would differ.
Prints one line per FMU: "FMU-FILE SHA256-OF-THE-RESULT", then "sys.path clean" if no folder of an
extracted FMU is left on sys.path, then "done".
"""

import hashlib
import sys
import tempfile

from fmpy import simulate_fmu

args = sys.argv[1:]
if args[0] == "--change-host-ballplate":
    args = args[1:]
    import ballplate.model.plant as host_plant

    def broken_step(*a, **k):
        raise RuntimeError("the host's ballplate ran inside an FMU")

    host_plant.step = broken_step
    host_plant.InitialPose.xb0 = 0.5

for fmu in args:
    result = simulate_fmu(fmu, stop_time=0.05, output_interval=1e-3)
    print(fmu, hashlib.sha256(result.tobytes()).hexdigest(), flush=True)
if not any(p.startswith(tempfile.gettempdir()) and "resources" in p for p in sys.path):
    print("sys.path clean")
print("done")
