"""Bad parameters and non-finite inputs on a fresh instance each, in one host process.

Usage: python bad_inputs.py plant|controller FMU. Prints "label: STATUS" per case ("ok" or the
fmi2Status number of the refused doStep), then "alive". The FMU's log (logging on) goes to stdout.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/, for helpers

from helpers.fmu import Slave, try_step  # noqa: E402
from helpers.inputs import nominal_inputs  # noqa: E402


def plant(fmu):
    for label, start in [("negative l", dict(l=-1.0)), ("unreachable", dict(ye0=0.6))]:
        s = Slave(fmu, start=start, logging=True)
        print(f"{label}:", try_step(s), flush=True)
        s.close()
    s = Slave(fmu, logging=True)
    s.set(q1_dot=float("nan"))
    print("nan input:", try_step(s), flush=True)
    s.set(q1_dot=0.1)
    print("after fix:", try_step(s), flush=True)
    s.close()


def controller(fmu):
    for label, start in [
        ("mu3_max", dict(mu3_max=0.0)),
        ("weights", dict(r_mu=-1.0)),
        ("goal", dict(y_g=0.7)),
        ("eps", dict(eps_stop=0.0)),
    ]:
        s = Slave(fmu, start=start, logging=True)
        print(f"{label}:", try_step(s), flush=True)
        s.close()
    s = Slave(fmu, logging=True)
    s.set(**nominal_inputs())
    s.set(theta_e=float("inf"))
    print("inf input:", try_step(s), flush=True)
    s.set(theta_e=0.0)
    print("after fix:", try_step(s), flush=True)
    s.close()


if __name__ == "__main__":
    {"plant": plant, "controller": controller}[sys.argv[1]](sys.argv[2])
    print("alive")
