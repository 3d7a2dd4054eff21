"""The paper case through our master on given FMU files, in a fresh host process of any Python.

Usage: python paper_case.py PLANT.fmu CONTROLLER.fmu OUT.csv [STOP_TIME]
Writes the CSV (every output of both instances, every step) and prints "done". The master and the
scenario come from this checkout (src/ is put on the path), the FMUs run the code they carry.
"""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT / "src"), str(ROOT / "tests")]

from ballplate.cosim.master import simulate  # noqa: E402
from helpers.systems import paper_system  # noqa: E402

plant, controller, out = sys.argv[1:4]
stop_time = float(sys.argv[4]) if len(sys.argv) > 4 else 12.0
sc = paper_system({"BallPlatePlant": plant, "TimeStateController": controller})
simulate(sc.components, sc.connections, stop_time=stop_time, step=sc.step, order=sc.order, csv=out, keep=False)
print("done")
