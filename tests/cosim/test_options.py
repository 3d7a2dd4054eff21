"""RunOptions: how the master runs a system, checked in one place when it is made, and documented one
row per field."""

import dataclasses
import inspect
import math
import re
from pathlib import Path

import pytest

from ballplate.cosim.master import simulate
from ballplate.cosim.options import FIELDS, MAX_STEPS, RunOptions, check_steps
from helpers.systems import paper_system

NAN = math.nan


def test_the_values_are_kept_in_their_canonical_types():
    o = RunOptions(stop_time=2, step=0.5, order="plant, controller", csv="out/run.csv", every=2)
    assert (o.stop_time, o.step, o.start_time) == (2.0, 0.5, 0.0) and isinstance(o.stop_time, float)
    assert o.order == ("plant", "controller") and o.csv == Path("out/run.csv") and o.checkpoint is None
    assert RunOptions(stop_time=1.0, step=0.1, order=["a", "b"]).order == ("a", "b")


def test_steps_and_rows_count_the_communication_points():
    o = RunOptions(stop_time=1.0, step=1e-3, every=10)
    assert o.steps == 1000 and o.rows == 101
    assert RunOptions(stop_time=3.0, step=0.5, start_time=1.0).steps == 4


@pytest.mark.parametrize(
    "changes, message",
    [
        (dict(start_time=NAN), "start_time nan: must be a finite number, s"),
        (dict(stop_time=0), "stop_time 0: must be a finite number > 0 s"),
        (dict(stop_time="30"), "stop_time '30': must be a finite number > 0 s"),
        (dict(stop_time=True), "stop_time True: must be a finite number > 0 s"),
        (dict(start_time=5.0, stop_time=2.0), "stop_time 2.0: must be a finite number > 5 s"),
        (dict(step=0.0), "step 0.0: must be a finite number > 0 s"),
        (dict(step=-0.001), "step -0.001: must be a finite number > 0 s"),
        (dict(stop_time=1e300), "stop time 1e+300 s with step 0.001 s gives 1e+303 steps; must be 1 to 1e+09"),
        (dict(stop_time=1e-9), "stop time 1e-09 s with step 0.001 s gives 1e-06 steps; must be 1 to 1e+09"),
        (dict(stop_time=0.0105), "stop_time - start_time = 0.0105 s is not a whole number of steps of 0.001 s"),
        (dict(algorithm="euler"), "algorithm 'euler': must be 'gauss-seidel' or 'jacobi'"),
        (dict(order=[]), "order []: must list instance names, e.g. ['controller', 'plant'] or 'controller,plant'"),
        (dict(order="plant,"), "order 'plant,': must list instance names"),
        (dict(order=[1, 2]), "order [1, 2]: must list instance names"),
        (dict(every=0), "every 0: must be a whole number from 1 to 1e+09"),
        (dict(every=1.5), "every 1.5: must be a whole number from 1 to 1e+09"),
        (dict(every=True), "every True: must be a whole number"),
        (dict(every=MAX_STEPS + 1), "every 1000000001: must be a whole number from 1 to 1e+09"),
        (dict(csv=""), "csv '': must be a path (str or Path), not empty, or None"),
        (dict(resume=3), "resume 3: must be a path (str or Path), not empty, or None"),
        (dict(keep="yes"), "keep 'yes': must be True or False"),
        (dict(csv="same.csv", checkpoint="same.csv"), "checkpoint same.csv: the run's CSV too"),
        (dict(csv="same.csv", resume="./same.csv"), "resume same.csv: the run's CSV too"),
        (dict(stop_when="converged"), "stop_when 'converged': must be an output 'instance.variable', or None"),
        (dict(stop_after=-1.0), "stop_after -1.0: must be a finite number >= 0 s"),
        (dict(stop_after=math.inf), "stop_after inf: must be a finite number >= 0 s"),
        (dict(progress=1), "progress 1: must be a function of the fraction done, or None"),
        (dict(log_to="log.txt"), "log_to 'log.txt': must be a function of a log line, or None"),
        (dict(on_rows=[]), "on_rows []: must be a function of (columns, rows), or None"),
        (dict(on_start=0), "on_start 0: must be a function of nothing, or None"),
    ],
)
def test_a_bad_field_is_one_value_error_naming_it_and_what_it_must_be(changes, message):
    with pytest.raises(ValueError) as caught:
        RunOptions(**{"stop_time": 30.0, "step": 1e-3, **changes})
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_a_changed_copy_is_checked_again():
    o = RunOptions(stop_time=1.0, step=1e-3)
    assert dataclasses.replace(o, every=5).every == 5 and o.every == 1
    with pytest.raises(ValueError, match="every 0: must be"):
        dataclasses.replace(o, every=0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.step = 2e-3


def test_the_command_lines_step_count_names_its_options():
    assert check_steps(30.0, 1e-3) == 30000
    with pytest.raises(ValueError, match=r"^--stop-time 1e\+300 s with --step 0.001 s gives 1e\+303 steps"):
        check_steps(1e300, 1e-3, stop_name="--stop-time", step_name="--step")


def test_every_field_is_documented_in_one_row_of_the_docstring_in_field_order():
    # cleandoc: 3.13 strips a docstring's common indent at compile time, 3.11 and 3.12 keep it
    rows = re.findall(r"^    (\w+): ", inspect.cleandoc(RunOptions.__doc__).split("Attributes:")[1], flags=re.M)
    assert tuple(rows) == FIELDS


def test_the_master_takes_the_options_or_their_fields_as_keywords_alike(fmus):
    sc = paper_system(fmus)
    options = sc.options(stop_time=0.01)
    by_object = simulate(sc.components, sc.connections, options)
    by_keywords = simulate(sc.components, sc.connections, stop_time=0.01, step=1e-3, order=sc.order)
    replaced = simulate(sc.components, sc.connections, options, every=5)
    assert by_object.columns == by_keywords.columns and (by_object.data == by_keywords.data).all()
    assert len(by_object.data) == 11 and len(replaced.data) == 3
    with pytest.raises(TypeError, match="must be a RunOptions"):
        simulate(sc.components, sc.connections, 0.01)
