"""ballplate: FMI 2.0 co-simulation components for the time-state control of a ball held between
a fixed floor and a board carried by a five-bar pantograph.

Pure models (no FMI): rolling.py (eq. 12-14), pantograph.py (Sec. 4.1, eq. 22-27), plant.py,
timestate.py (Sec. 3, 4.3), reference.py (the in-process closed loop).
"""
__version__ = "0.1.0"
