"""autopilot: the flight controller of the ftsitl stack (FDD, estimators, switching NTSMC,
flight modes, missions, the MAVLink process). See docs/architecture.md."""
from ftsitl import kernel_cache as _kernel_cache

_kernel_cache.configure()  # numba's cache keyed to the kernel sources, before any kernel is defined
