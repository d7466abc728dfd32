"""sitl_plant: the simulated quadrotor ("true world") of the ftsitl flight stack.

Paper model (Hou, Lu, Tu 2020, eq. 1-4), paper frame (z up). See README.md and the
module docstrings: airframe, dynamics, rotors, disturbances, sensors, world.
"""

from ftsitl import kernel_cache as _kernel_cache

_kernel_cache.configure()  # numba's cache keyed to the kernel sources, before any kernel is defined

from .airframe import Airframe, AirframeError, default_airframe, load_airframe, paper_airframe_path
from .world import World, world_advance

__all__ = ["Airframe", "AirframeError", "World", "default_airframe", "load_airframe",
           "paper_airframe_path", "world_advance"]
