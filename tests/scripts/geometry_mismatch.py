"""A controller with another l than the plant: the first step is held, the second refused.

Usage: python geometry_mismatch.py CONTROLLER_FMU. Prints "first: STATUS [speeds]", "mismatch:
STATUS" and "alive"; the FMU's log goes to stdout.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/, for helpers

from helpers.fmu import Slave, try_step  # noqa: E402
from helpers.inputs import nominal_inputs  # noqa: E402

s = Slave(sys.argv[1], start=dict(l=0.239), logging=True)
s.set(**nominal_inputs())
print("first:", try_step(s), s.get("q1_dot", "q2_dot", "q3_dot"), flush=True)
print("mismatch:", try_step(s), flush=True)
s.close()
print("alive")
