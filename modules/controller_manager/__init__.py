"""The controller manager: TEO's control boards (joint and Cartesian) over simulated or CAN hardware.

Hardware sits behind `backends.Backend` (`sim` = the simulator's hardware keys, `can` = CiA 402
drives over python-can + canopen); `control_board` adds modes, limits and the watchdog on top.
"""
