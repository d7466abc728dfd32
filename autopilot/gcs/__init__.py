"""The vehicle's ground-station-facing MAVLink services (pure state machines, no sockets).

``mission_server``: the vehicle side of the mission protocol.
"""
