"""Every bad input and out-of-order call we know of, tried on a fresh FMU instance each.

Run as `python tests/scripts/fault_cases.py PLANT_FMU CONTROLLER_FMU` (FMI 2.0 or 3.0): prints one JSON line per case
(fmu, case, the status of the call that should fail, the messages logged at error or warning level,
whether the instance could be freed), then "alive". tests/fmu/test_reliability.py runs it in a
subprocess and checks the table.
"""

import json
import math
import sys

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave

STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]

CONTROLLER_OK = dict(xb=0.03, yb=-0.02, xe=0.1, ye=0.28, theta_e=0.0)  # q1, q2 filled in at run time


class Instance:
    def __init__(self, path, unzipped):
        self.md = read_model_description(path)
        self.version = int(self.md.fmiVersion[0])
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.log = []

        def logger(status, message):
            if status >= 1:
                self.log.append(message.decode("utf-8", "replace"))

        cls = FMU2Slave if self.version == 2 else FMU3Slave
        self.fmu = cls(
            guid=self.md.guid,
            unzipDirectory=unzipped,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="case",
        )
        if self.version == 2:
            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: logger(status, message))
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self._cb = cb
            self.fmu.instantiate(callbacks=cb, loggingOn=True)
        else:
            self.fmu.instantiate(
                loggingOn=True, logMessage=lambda env, status, category, message: logger(status, message)
            )
        self.t = 0.0

    def set(self, **values):
        for name, value in values.items():
            v = self.vars[name]
            getattr(self.fmu, f"set{v.type}")([v.valueReference], [value])

    def get(self, name):
        v = self.vars[name]
        return getattr(self.fmu, f"get{v.type}")([v.valueReference])[0]

    def init(self, **start):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.set(**start)
        self.fmu.exitInitializationMode()

    def step(self, t=None, h=1e-3):
        t = self.t if t is None else t
        try:
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            self.t = t + h
            return "ok"
        except FMICallException as e:
            return STATUS[e.status]

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        return True


def main(plant_fmu, controller_fmu):
    unz = {plant_fmu: extract(plant_fmu), controller_fmu: extract(controller_fmu)}
    fmi = int(read_model_description(plant_fmu).fmiVersion[0])

    def case(fmu, name, run):
        inst = Instance(fmu, unz[fmu])
        try:
            status = run(inst)
        except FMICallException as e:
            status = STATUS[e.status]
        row = dict(
            fmu="plant" if fmu == plant_fmu else "controller",
            case=name,
            status=status,
            messages=inst.log[-3:],
            readable=None,
        )
        try:
            row["readable"] = math.isfinite(inst.get("xb" if fmu == plant_fmu else "q1_dot"))  # an output
        except Exception:
            row["readable"] = False
        row["freed"] = inst.free()
        print(json.dumps(row), flush=True)

    # -- plant: inputs -----------------------------------------------------------------------
    for var in ("q1_dot", "q2_dot", "q3_dot"):
        for value in (math.nan, math.inf, -math.inf, 1e300):
            case(
                plant_fmu,
                f"{var} = {value!r}",
                lambda s, var=var, value=value: (s.init(), s.set(**{var: value}), s.step())[2],
            )
    # -- plant: parameters ---------------------------------------------------------------------
    for name, start in [
        ("l = 0", dict(l=0.0)),
        ("l = -1", dict(l=-1.0)),
        ("d = -0.01", dict(d=-0.01)),
        ("d = 2 l", dict(d=0.476)),
        ("board_half_width = 0", dict(board_half_width=0.0)),
        ("max_joint_speed = 0", dict(max_joint_speed=0.0)),
        ("unreachable initial pose", dict(xe0=0.0, ye0=0.6)),
        ("initial pose at a singularity", dict(xe0=0.025, ye0=0.475342986)),
        ("theta_e0 = nan", dict(theta_e0=math.nan)),
        ("l = inf", dict(l=math.inf)),
        ("rolling_ratio = nan", dict(rolling_ratio=math.nan)),
        ("rolling_ratio = 0", dict(rolling_ratio=0.0)),
        ("motor_lag = inf", dict(motor_lag=math.inf)),
        ("ball_radius = -0.02", dict(ball_radius=-0.02)),
        ("sensor_noise = nan", dict(sensor_noise=math.nan)),
        ("sensor_delay = 5000", dict(sensor_delay=5000)),
        *([("sensor_seed = -1", dict(sensor_seed=-1))] if fmi == 2 else []),  # FMI 3.0: a UInt64
        ("speed_limit_mode = 7", dict(speed_limit_mode=7)),
    ]:
        case(plant_fmu, name, lambda s, start=start: (s.init(**start), s.step())[1])
    case(
        plant_fmu,
        "q1_dot = nan (saturating)",
        lambda s: (s.init(speed_limit_mode=1), s.set(q1_dot=math.nan), s.step())[2],
    )
    # -- plant: call order ---------------------------------------------------------------------
    case(plant_fmu, "doStep before initialisation", lambda s: s.step())
    case(plant_fmu, "doStep not where the last step ended", lambda s: (s.init(), s.step(), s.step(t=0.5))[2])
    case(plant_fmu, "doStep with h = 0", lambda s: (s.init(), s.step(h=0.0))[1])
    case(plant_fmu, "doStep with h = -1e-3", lambda s: (s.init(), s.step(h=-1e-3))[1])

    def fixed_after_init(s):
        s.init()
        s.set(l=0.3)
        return "ignored" if s.get("l") == 0.238 else "ACCEPTED"

    case(plant_fmu, "set a fixed parameter after initialisation", fixed_after_init)

    def set_output(s):
        s.init()
        s.set(xb=1.0)
        return "ignored" if s.get("xb") == 0.03 else "ACCEPTED"

    case(plant_fmu, "set an output", set_output)
    # -- plant: physics ------------------------------------------------------------------------
    case(
        plant_fmu,
        "motion into a singularity",
        lambda s: (s.init(xe0=0.0, ye0=0.45), s.set(q1_dot=-1.0, q2_dot=1.0), s.step(h=0.5))[2],
    )
    case(
        plant_fmu,
        "motion out of the workspace",
        lambda s: (s.init(xe0=0.0, ye0=0.45), s.set(q1_dot=10.0, q2_dot=-10.0), s.step(h=0.1))[2],
    )
    case(
        plant_fmu,
        "ball leaves the board",
        lambda s: (s.init(xb0=0.149, yb0=0.0), s.set(q1_dot=1.0, q2_dot=1.0), s.step(h=0.05))[2],
    )

    # -- controller ----------------------------------------------------------------------------
    from ballplate.model.pantograph import Geometry, inverse  # the test's own copy, only for a consistent input

    q1, q2 = inverse(Geometry(), 0.1, 0.28)
    ok = dict(CONTROLLER_OK, q1=q1, q2=q2)
    for var in ("xb", "yb", "xe", "ye", "theta_e", "q1", "q2"):
        for value in (math.nan, math.inf, -math.inf, 1e300):
            case(
                controller_fmu,
                f"{var} = {value!r}",
                lambda s, var=var, value=value: (s.init(), s.set(**ok), s.step(), s.set(**{var: value}), s.step())[4],
            )
    for name, start in [
        ("mu3_max = 0", dict(mu3_max=0.0)),
        ("eps_stop = 0", dict(eps_stop=0.0)),
        ("eps_stop = -1", dict(eps_stop=-1.0)),
        ("q_ball = -20 (Q not positive semidefinite)", dict(q_ball=-20.0)),
        ("r_mu = 0", dict(r_mu=0.0)),
        ("q_board = 0, q_psi = 0 (no stabilising LQ solution)", dict(q_ball=0.0, q_board=0.0, q_psi=0.0)),
        ("l = 0", dict(l=0.0)),
        ("d = 2 l", dict(d=0.476)),
        ("unreachable goal", dict(y_g=0.7)),
        ("tau_max = 0", dict(tau_max=0.0)),
        ("command_delay = 2", dict(command_delay=2)),
        ("turn_margin = 2", dict(turn_margin=2.0)),
        ("turn_rule = 5", dict(turn_rule=5)),
        ("family_size = 0", dict(family_size=0)),
        ("ball_edge = 0.2", dict(ball_edge=0.2)),
        ("eps_restart below eps_stop", dict(eps_restart=1e-7)),
        ("max_restarts = -2", dict(max_restarts=-2)),
        ("mismatch_tol = 0", dict(mismatch_tol=0.0)),
        ("motor_lag = -0.01", dict(motor_lag=-0.01)),
        ("time_budget = nan", dict(time_budget=math.nan)),
    ]:
        case(controller_fmu, name, lambda s, start=start: (s.init(**start), s.set(**ok), s.step())[2])
    case(
        controller_fmu,
        "another l than the plant (second step)",
        lambda s: (s.init(l=0.239), s.set(**ok), s.step(), s.step())[3],
    )
    case(controller_fmu, "doStep before initialisation", lambda s: s.step())
    print("alive", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
