"""l1track's controller in other loops: RotorPy 3.0's simulator (``interop.rotorpy``,
``docs/rotorpy.md``), MAVLink offboard control (``l1track offboard``) and a MAVLink test vehicle
flying l1track's plant (``l1track sitl``, ``docs/offboard.md``).

Optional dependencies (rotorpy, pymavlink) are imported lazily by the modules that need them;
:mod:`l1track.interop.frames` needs numpy only.
"""
