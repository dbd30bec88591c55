"""The safety layer: a memory of echoes and the admissible-command filter before the wire.

:mod:`~navfusion.safety.echoes` keeps recent sonar echoes in the odometry frame;
:mod:`~navfusion.safety.admissible` admits a command only if the braking sweep of the robot's
footprint stays clear of them; :mod:`~navfusion.safety.guard` runs both once per cycle inside
:class:`navfusion.loop.FusedLoop`. The guarantee and its limits: docs/safety.md.
"""
