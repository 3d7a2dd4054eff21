"""The native plant FMU is the pythonfmu plant's twin on paper: the same model description but for
its generationTool and guid, the files of a native FMU and no others, a guid its binary checks."""

import dataclasses
import re
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from ballplate.fmu import cbuild, ctables, toolchain
from ballplate.model import declared
from helpers.fmu import _callbacks

ATTRIBUTES = ("name", "valueReference", "causality", "variability", "initial", "start", "unit", "description")


def variables(fmu: str) -> list[tuple]:
    md = read_model_description(fmu)
    return [(*(getattr(v, a) for a in ATTRIBUTES), v.type) for v in md.modelVariables]


def xml(fmu: str) -> str:
    with zipfile.ZipFile(fmu) as z:
        return z.read("modelDescription.xml").decode("utf-8")


def test_every_variable_is_declared_as_the_pythonfmu_plant_declares_it(plants):
    python, native = variables(plants["pythonfmu"]), variables(plants["native"])
    assert len(native) == 46
    assert [v[0] for v in native] == [v[0] for v in python]  # names, in the same order
    assert native == python


def test_the_model_description_differs_from_the_pythonfmu_one_only_in_generation_tool_and_guid(plants):
    python, native = xml(plants["pythonfmu"]), xml(plants["native"])
    tool, guid = (re.search(rf'{a}="([^"]*)"', native).group(1) for a in ("generationTool", "guid"))
    assert tool == cbuild.GENERATION_TOOL.format(fmi=2)
    assert guid != re.search(r'guid="([^"]*)"', python).group(1)
    assert re.search(r'generationTool="([^"]*)"', python).group(1) != tool
    assert native == re.sub(r'generationTool="[^"]*"', f'generationTool="{tool}"', python, count=1).replace(
        re.search(r'guid="([^"]*)"', python).group(1), guid, 1
    )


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
