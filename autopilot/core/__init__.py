"""The control core: the inner loop's kernel (:func:`control_step`, its stages in order,
:mod:`autopilot.core.step`), the layout of its arrays declared once
(:mod:`autopilot.core.layout`: the offsets ``S_*`` into the state, ``T_*`` into the
telemetry, ``W_*`` into the scratch array, and :func:`telemetry_columns`) and the Python
holder of those arrays (:class:`ControlCore`)."""
from . import layout
from .control_core import ControlCore
from .layout import SCRATCH, STATE, TELEMETRY, Region, telemetry_columns
from .step import CONTROL_RATE_HZ, control_step

# the generated offsets, for the users of ``from autopilot.core import T_LOST, ...``
globals().update(layout.OFFSETS)

__all__ = ["CONTROL_RATE_HZ", "ControlCore", "Region", "SCRATCH", "STATE", "TELEMETRY", "control_step",
           "layout", "telemetry_columns", *layout.OFFSETS]
