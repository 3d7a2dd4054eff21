"""The FMU side: the FMU base (slave.SafeSlave) that every ballplate FMU shares, its binary, and the build.

Inside an FMU run only `fmi2` (pythonfmu's classes), `slave`, `variables`, `state`, `units` and
`structure` (with `ballplate.model`), from the FMU's private copy; `build` and `native` (the C
loader that is the FMU's linux64 binary, compiled by the build) run on the developer's side. The
adapter scripts themselves are in the top-level `fmu_src/`, installed with the package as
`ballplate.fmu.adapters` (in a checkout, installed editable or not at all, the stub package `adapters/` here
puts `fmu_src/` on its path).
"""
