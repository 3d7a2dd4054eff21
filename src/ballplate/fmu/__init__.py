"""The FMU side: the pythonfmu adapter base that every ballplate FMU shares, and the build.

Inside an FMU run only `slave`, `variables`, `state` and `units` (with `ballplate.model`); `build`
runs on the developer's side. The adapter scripts themselves are in the top-level `fmu_src/`,
installed with the package as `ballplate.fmu.adapters`.
"""
