"""The demo's path geometry (no processes): distances to the mission path and the square's
legs in the vehicle's local frame."""
from __future__ import annotations

import math

import numpy as np

from groundstation.harness.demo import distance_to_path, legs_ned
from groundstation.mission.square import square_mission


def test_distance_to_path():
    path = np.array([[0, 0, -2], [6, 0, -2], [6, 6, -2]], float)
    pts = np.array([[3, 0.5, -2], [6, 3, -2.5], [7, -1, -2], [0, 0, -2]], float)
    np.testing.assert_allclose(distance_to_path(pts, path), [0.5, 0.5, math.sqrt(2), 0.0])


def test_square_legs_in_the_vehicle_frame():
    items = square_mission(6.0, 2.5, 47.397742, 8.545594, 1.0)
    legs = legs_ned(items, 47.397742, 8.545594)
    assert legs.shape == (5, 3)        # takeoff point + 4 corners
    np.testing.assert_allclose(legs[:, 2], -2.5)
    np.testing.assert_allclose(legs[2, :2], [6.0, 6.0], atol=0.01)   # within the radius difference
