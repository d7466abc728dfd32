"""MAVLink 2 and the common dialect, for every module of the project.

``MAVLINK20`` makes pymavlink's ``mavutil`` speak MAVLink 2 (it tests only that the variable
exists); it must be set before ``mavutil`` is first imported, so it is set here, once, and
every module takes the dialect from here instead of setting it itself.
"""
import os

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

__all__ = ["mavlink2"]
