"""One short run in a fresh host process that then exits normally (the exit is what is tested).

Usage:
    python host_exit.py fmpy FMU [FMU ...]         fmpy.simulate_fmu of each FMU in turn
    python host_exit.py master PLANT CONTROLLER    our master on the paper case
    python host_exit.py libcosim SSP               libcosim on the SSP
Prints "done" before exiting; the exit code is the host's.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/, for helpers


def fmpy_host(*fmus):
    from fmpy import simulate_fmu

    # the plant moving; the controller on the paper's turn rule, which plans nothing (the exit is what
    # is tested, and a plan costs 0.4 s, 20 s under valgrind)
    for fmu in fmus:
        start = {"q1_dot": 0.1} if "Plant" in Path(fmu).name else {"turn_rule": 0}
        simulate_fmu(fmu, stop_time=0.02, output_interval=1e-3, start_values=start)


def master_host(plant, controller):
    from ballplate.cosim.master import simulate
    from helpers.systems import paper_system

    sc = paper_system({"BallPlatePlant": plant, "TimeStateController": controller})
    simulate(sc.components, sc.connections, stop_time=0.02, step=1e-3, order=sc.order, keep=False)


def libcosim_host(ssp):
    import gc

    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(ssp)
    assert ex.simulate_until(int(0.02e9))
    del ex
    gc.collect()


if __name__ == "__main__":
    {"fmpy": fmpy_host, "master": master_host, "libcosim": libcosim_host}[sys.argv[1]](*sys.argv[2:])
    print("done", flush=True)
