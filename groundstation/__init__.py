"""groundstation: the ground station of the ftsitl stack (link, missions, commands,
telemetry) and, in ``groundstation.harness``, the harness that runs the plant and the
autopilot (scenarios, campaigns, the demo, the paper report). See docs/architecture.md."""
