"""The harness: runs the plant and the autopilot, in process or as processes, and judges
their flights (scenarios, campaigns, the demo, the paper report, ``groundstation sitl``).

The only part of ``groundstation`` that imports ``autopilot`` or ``sitl_plant``.
"""
