"""Observation sources beyond the sonar ring (:mod:`navfusion.sonar`).

* :mod:`~navfusion.sources.can_range`: a CAN range-sensor board (python-can + a DBC layout);
  its mission section is :mod:`~navfusion.sources.can_config` (docs/can.md).
"""
