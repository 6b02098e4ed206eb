"""l1track's controller talking to autopilots: frame and thrust conversions, MAVLink offboard
control (``l1track offboard``) and a MAVLink test vehicle flying l1track's plant
(``l1track sitl``). See ``docs/offboard.md``.

pymavlink (extra ``l1track[mavlink]``) is imported only by the MAVLink modules;
:mod:`l1track.interop.frames` needs numpy only.
"""
