"""Many fresh host processes per host kind, counting how many exit with rc 0 (acceptance figure).

Usage: python exit_soak.py N PLANT_FMU CONTROLLER_FMU SSP. Prints one line per host kind:
"KIND: ok/N, exit codes {...}".
"""

import collections
import subprocess
import sys
from pathlib import Path

HOST = Path(__file__).with_name("host_exit.py")


def soak(n, args):
    codes = collections.Counter()
    for _ in range(n):
        proc = subprocess.run([sys.executable, str(HOST), *args], capture_output=True, text=True, timeout=300)
        codes[proc.returncode if "done" in proc.stdout else f"{proc.returncode} (no run)"] += 1
    return codes


if __name__ == "__main__":
    n, plant, controller, ssp = int(sys.argv[1]), *sys.argv[2:5]
    for kind, args in (
        ("fmpy plant", ["fmpy", plant]),
        ("fmpy controller", ["fmpy", controller]),
        ("our master", ["master", plant, controller]),
        ("libcosim ssp", ["libcosim", ssp]),
    ):
        codes = soak(n, args)
        print(f"{kind}: {codes.get(0, 0)}/{n} rc 0, exit codes {dict(codes)}", flush=True)
