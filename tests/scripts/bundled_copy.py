"""Run an FMU in a host where ballplate is not importable: it must use the copy it bundles.

Usage: python -S bundled_copy.py FMU START_JSON PURELIB. -S keeps the site module (and so the
editable install of ballplate) away; PURELIB is put on the path by hand for numpy and fmpy.
Prints "rows N from PATH-OF-THE-BALLPLATE-USED"; exits 1 if ballplate was importable.
"""
import json
import sys

sys.path.append(sys.argv[3])
try:
    import ballplate  # noqa: F401

    print("ballplate importable")
    sys.exit(1)
except ImportError:
    pass

from fmpy import simulate_fmu  # noqa: E402

r = simulate_fmu(sys.argv[1], stop_time=0.05, output_interval=1e-3, start_values=json.loads(sys.argv[2]))
print("rows", len(r), "from", sys.modules["ballplate"].__file__)
