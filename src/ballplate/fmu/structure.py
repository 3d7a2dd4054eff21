"""The ModelStructure of a ballplate FMU: what its outputs truly depend on.

pythonfmu lists the outputs without dependencies, which tells an importer that every output may
depend directly on every input (so a plant/controller loop looks algebraic). Ours are computed
in doStep only: at a communication point they do not depend on the inputs set there, which
`dependencies=""` says. Outputs whose initial value is calculated from parameters during
initialisation are listed in InitialUnknowns with those parameters, as FMI 2.0 requires.
"""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement


def declare_dependencies(root: Element, initial_dependencies: dict[str, tuple[str, ...]]) -> None:
    """Rewrite <ModelStructure> of a model description (initial_dependencies: calculated output ->
    the parameters its initial value depends on)."""
    index = {sv.get("name"): i + 1 for i, sv in enumerate(root.find("ModelVariables"))}
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    if outputs is not None:
        for unknown in outputs:
            unknown.set("dependencies", "")  # no direct feedthrough: outputs change only in doStep
    if initial_dependencies:
        initial = SubElement(structure, "InitialUnknowns")
        for name in sorted(initial_dependencies, key=index.__getitem__):
            deps = sorted(index[p] for p in initial_dependencies[name])
            SubElement(initial, "Unknown", index=str(index[name]), dependencies=" ".join(map(str, deps)))
