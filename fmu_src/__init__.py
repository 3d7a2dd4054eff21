"""The pythonfmu adapter scripts, one thin script per FMU (installed as `ballplate.fmu.adapters`).

Each script is built into its own FMU by `ballplate.fmu.build`; this file only makes the folder
a package so that the scripts ship with an installed wheel.
"""
