"""The native plant FMU is the pythonfmu plant's twin on paper: the same model description but for
its generationTool and guid, plus its Model Exchange interface (fmu/mexchange.py: the ModelExchange
element, the states' derivatives and event indicators as local variables after every other, the
model structure they need, the outputs' dependencies on the states), the files of a native FMU and
no others, a guid its binary checks."""

import dataclasses
import difflib
import re
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from ballplate.fmu import cbuild, ctables, mexchange, toolchain
from ballplate.model import declared, plant
from helpers.fmu import _callbacks

ATTRIBUTES = ("name", "valueReference", "causality", "variability", "initial", "start", "unit", "description")


def variables(fmu: str) -> list[tuple]:
    md = read_model_description(fmu)
    return [(*(getattr(v, a) for a in ATTRIBUTES), v.type) for v in md.modelVariables]


def xml(fmu: str) -> str:
    with zipfile.ZipFile(fmu) as z:
        return z.read("modelDescription.xml").decode("utf-8")


def test_every_variable_is_declared_as_the_pythonfmu_plant_declares_it_then_come_the_model_exchange_locals(plants):
    python, native = variables(plants["pythonfmu"]), variables(plants["native"])
    assert len(python) == 46 and native[:46] == python  # no value reference of co-simulation moves
    locals_ = [f"der({name})" for name in plant.STATE_OUTPUTS] + [name for name, _, _ in mexchange.INDICATORS]
    assert [(v[0], v[1], v[2], v[3], v[4]) for v in native[46:]] == [
        (name, 46 + i, "local", "continuous", "calculated") for i, name in enumerate(locals_)
    ]


def test_the_model_description_is_the_pythonfmu_ones_but_for_generation_tool_and_guid_plus_model_exchange(plants):
    python, native = xml(plants["pythonfmu"]), xml(plants["native"])
    tool, guid = (re.search(rf'{a}="([^"]*)"', native).group(1) for a in ("generationTool", "guid"))
    assert tool == cbuild.GENERATION_TOOL.format(fmi=2)
    assert guid != re.search(r'guid="([^"]*)"', python).group(1)
    assert re.search(r'generationTool="([^"]*)"', python).group(1) != tool
    twin = re.sub(r'generationTool="[^"]*"', f'generationTool="{tool}"', python, count=1).replace(
        re.search(r'guid="([^"]*)"', python).group(1), guid, 1
    )
    assert native == mexchange.with_model_exchange(twin.encode(), 2).decode()


def test_model_exchange_adds_lines_and_changes_only_the_root_and_the_outputs_dependencies(plants):
    python = xml(plants["pythonfmu"])
    added = mexchange.with_model_exchange(python.encode(), 2).decode()
    diff = [d for d in difflib.ndiff(python.splitlines(), added.splitlines()) if d[:1] in "-+"]
    removed = [d[2:].strip() for d in diff if d.startswith("-")]
    assert removed[0].startswith("<fmiModelDescription ") and len(removed) == 1 + 26
    assert all(re.fullmatch(r'<Unknown index="\d+" dependencies=""/>', line) for line in removed[1:])
    assert '<ModelExchange modelIdentifier="BallPlatePlant" needsExecutionTool="false"' in added
    assert 'numberOfEventIndicators="2"' in added


def test_fmpy_validates_the_description_and_reads_the_states_and_indicators(plants):
    assert validate_fmu(plants["native"]) == []
    md = read_model_description(plants["native"], validate=True)
    assert (md.numberOfContinuousStates, md.numberOfEventIndicators) == (13, 2)
    assert [d.variable.name for d in md.derivatives] == [f"der({n})" for n in plant.STATE_OUTPUTS]
    assert [d.variable.derivative.name for d in md.derivatives] == list(plant.STATE_OUTPUTS)
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "BallPlatePlant"


def test_the_fmu_holds_its_description_dependencies_and_one_binary_per_platform(plants):
    with zipfile.ZipFile(plants["native"]) as z:
        names = sorted(z.namelist())
        dependencies = z.read("documentation/externalDependencies.txt").decode()
    assert names == [
        "binaries/aarch64-linux/BallPlatePlant.so",
        "binaries/linux64/BallPlatePlant.so",
        "binaries/win64/BallPlatePlant.dll",
        "documentation/externalDependencies.txt",
        "modelDescription.xml",
    ]
    assert "No Python" in dependencies
    for line in ("binaries/linux64: x86_64 Linux, glibc 2.17", "binaries/aarch64-linux: 64-bit ARM Linux, glibc 2.17"):
        assert line in dependencies and "libc.so.6 and libm.so.6" in dependencies
    assert "binaries/win64: 64-bit Windows: KERNEL32.dll and the Universal C Runtime" in dependencies


def test_a_system_compiler_builds_for_linux64_alone_and_zig_for_every_platform():
    from ballplate.fmu import platforms

    assert platforms.buildable(toolchain.Toolchain(("gcc",), zig=False)) == ("linux64",)
    assert platforms.buildable(toolchain.Toolchain(("zig", "cc"), zig=True)) == ("linux64", "win64", "aarch64-linux")


def test_a_platform_that_is_none_is_one_clear_error(plants, tmp_path):
    message = r"platform darwin64: must be one of linux64, win64, aarch64-linux"
    with pytest.raises(cbuild.NativeBuildError, match=message):
        cbuild.build_native(
            "BallPlatePlant", Path(plants["pythonfmu"]).parent, out=tmp_path / "x.fmu", platform_names=["darwin64"]
        )


def test_the_build_tells_the_native_kind_from_the_pythonfmu_kinds(plants):
    from ballplate.fmu.build import fmu_kind

    assert (fmu_kind(plants["native"]), fmu_kind(plants["pythonfmu"])) == ("native", "self-contained")


def test_the_binary_refuses_an_instantiation_with_the_pythonfmu_plants_guid_and_says_why(plants):
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    log = []
    md = read_model_description(plants["native"])
    python_guid = read_model_description(plants["pythonfmu"]).guid
    fmu = FMU2Slave(
        guid=python_guid, unzipDirectory=extract(plants["native"]), modelIdentifier="BallPlatePlant", instanceName="i"
    )
    callbacks = _callbacks(log.append)
    with pytest.raises(Exception, match="instantiate"):
        fmu.instantiate(callbacks=callbacks, loggingOn=False)
    assert log == [(4, "fmi2Instantiate: the GUID is not this FMU's (its modelDescription.xml has it)")]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=fmu.unzipDirectory, modelIdentifier="BallPlatePlant", instanceName="i")
    fmu.instantiate(callbacks=callbacks, loggingOn=False)  # its own guid: an instance
    fmu.freeInstance()


def _sets(cls: type) -> list[type]:
    """A parameter set and the sets nested in it, nested first."""
    nested = [declared.declaration(f) for f in dataclasses.fields(cls)]
    return [s for d in nested if isinstance(d, declared.Group) for s in _sets(d.cls)] + [cls]


@pytest.mark.parametrize("model, rules", [("BallPlatePlant", 1), ("TimeStateController", 5)])
def test_each_rule_of_the_fmus_parameter_sets_is_a_c_function_named_module_name(model, rules):
    # the generated build_ functions call them by that name (ctables._c_rule): a rule named otherwise in C
    # would fail the build
    sources = "".join(p.read_text() for p in toolchain.CMODEL.glob("*.c"))
    names = [
        ctables._c_rule(r) for cls in cbuild._parts(model).parameters for s in _sets(cls) for r in declared.rules(s)
    ]
    assert len(names) == rules
    for name in names:
        module, function = name.split("_", 1)
        assert re.search(rf"^int {name}\(", sources, re.M), name
        assert not re.search(rf"^int {function}\(", sources, re.M), function  # not bare as well
