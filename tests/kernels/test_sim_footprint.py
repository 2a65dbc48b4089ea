"""Exact gaps between the box footprint and circles or wall boxes: hand cases, grazing contact,
rotated boxes, and a dense-sampling check on random scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from lfhcp_data.kernels.sim.footprint import (
    JACKAL_LENGTH,
    JACKAL_WIDTH,
    box_circle_gaps,
    box_corners,
    box_wall_gaps,
)

HL, HW = 0.25, 0.2


def circle_gap(pose, centre, radius=0.5) -> float:
    return float(
        box_circle_gaps(np.array([pose], float), HL, HW, np.array([[centre]], float), np.array([radius]))[
            0, 0
        ]
    )


def wall_gap(pose, wall) -> float:
    return float(box_wall_gaps(np.array([pose], float), HL, HW, np.array([wall], float))[0, 0])


def test_jackal_size():
    assert (JACKAL_LENGTH, JACKAL_WIDTH) == (0.508, 0.430)


def test_circle_ahead_beside_and_off_the_corner():
    assert circle_gap((0, 0, 0), (2.0, 0.0)) == pytest.approx(2.0 - HL - 0.5)
    assert circle_gap((0, 0, 0), (0.0, -1.0)) == pytest.approx(1.0 - HW - 0.5)
    assert circle_gap((0, 0, 0), (1.0, 1.0)) == pytest.approx(math.hypot(1 - HL, 1 - HW) - 0.5)


def test_touching_and_grazing_count_as_contact():
    assert circle_gap((0, 0, 0), (HL + 0.5, 0.0)) == 0.0  # exactly touching the front face
    assert circle_gap((0, 0, 0), (HL + 0.3, 0.1)) == 0.0  # overlapping
    assert circle_gap((0, 0, 0), (0.0, 0.0)) == 0.0  # centre inside the box
    assert circle_gap((0, 0, 0), (HL + 0.5 + 1e-9, 0.0)) == pytest.approx(1e-9, abs=1e-12)  # a hair apart


def test_rotated_box_against_a_circle():
    # Turned by 90 degrees, the box's half width now faces +x.
    assert circle_gap((1.0, 2.0, math.pi / 2), (3.0, 2.0)) == pytest.approx(2.0 - HW - 0.5)
    # Turned by 45 degrees, the corner (HL, HW) points at angle 45 deg + atan(HW / HL).
    yaw = math.pi / 4
    corner = np.array([HL * math.cos(yaw) - HW * math.sin(yaw), HL * math.sin(yaw) + HW * math.cos(yaw)])
    direction = corner / np.linalg.norm(corner)
    centre = corner + direction * 0.8  # along the corner's diagonal, off the corner
    assert circle_gap((0, 0, yaw), centre) == pytest.approx(0.3, abs=1e-12)


def test_empty_circle_slots_are_infinitely_far():
    gaps = box_circle_gaps(
        np.zeros((1, 3)), HL, HW, np.array([[[np.nan, np.nan], [1.0, 0.0]]]), np.array([np.nan, 0.5])
    )
    assert gaps[0, 0] == np.inf and gaps[0, 1] == pytest.approx(1.0 - HL - 0.5)


def test_wall_face_and_corner_gaps():
    assert wall_gap((0, 0, 0), (1.0, -1.0, 2.0, 1.0)) == pytest.approx(1.0 - HL)
    assert wall_gap((0, 0, 0), (1.0, 1.0, 2.0, 2.0)) == pytest.approx(math.hypot(1 - HL, 1 - HW))


def test_wall_touching_and_rotated_corner_contact():
    assert wall_gap((0, 0, 0), (HL, -1.0, 2.0, 1.0)) == 0.0  # face to face
    yaw = math.pi / 4
    reach = (HL + HW) / math.sqrt(2)  # the turned box's half extent along x
    assert wall_gap((0, 0, yaw), (reach, -1.0, reach + 1, 1.0)) == 0.0  # its corner touches the wall
    assert wall_gap((0, 0, yaw), (reach + 0.1, -1.0, reach + 1, 1.0)) == pytest.approx(0.1, abs=1e-12)


def test_a_cross_overlap_with_no_corner_inside_is_contact():
    # A long thin wall straight through the box's middle: no corner of either lies in the other.
    assert wall_gap((0, 0, 0), (-0.05, -3.0, 0.05, 3.0)) == 0.0


def test_a_wall_corner_nearest_to_a_turned_box_face():
    # Turned by 45 degrees, the box's front face has the outward normal (1, 1) / sqrt 2; a wall box
    # whose lower-left corner sits d along that normal from the face's middle is d away, corner to face.
    yaw, d = math.pi / 4, 0.3
    normal = np.array([math.cos(yaw), math.sin(yaw)])
    corner = (HL + d) * normal
    assert wall_gap((0, 0, yaw), (corner[0], corner[1], corner[0] + 1, corner[1] + 1)) == pytest.approx(
        d, abs=1e-12
    )


def test_empty_wall_slots_are_infinitely_far():
    gaps = box_wall_gaps(np.zeros((1, 3)), HL, HW, np.array([[[np.nan] * 4, [1.0, -1.0, 2.0, 1.0]]]))
    assert gaps[0, 0] == np.inf and gaps[0, 1] == pytest.approx(1.0 - HL)


def _boundary(corners: np.ndarray, n: int = 400) -> np.ndarray:
    """n points per side along a closed polygon (4, 2)."""
    s = np.linspace(0, 1, n, endpoint=False)[:, None]
    return np.concatenate([a + s * (b - a) for a, b in zip(corners, np.roll(corners, -1, axis=0))])


def test_wall_gaps_match_dense_sampling_on_random_scenes():
    rng = np.random.default_rng(11)
    for _ in range(200):
        pose = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-math.pi, math.pi)])
        lo = rng.uniform(-1.5, 1.0, 2)
        wall = np.concatenate([lo, lo + rng.uniform(0.05, 1.5, 2)])
        gap = wall_gap(pose, wall)
        box = _boundary(box_corners(pose, HL, HW))
        rect = _boundary(
            np.array([[wall[0], wall[1]], [wall[2], wall[1]], [wall[2], wall[3]], [wall[0], wall[3]]])
        )
        sampled = cKDTree(rect).query(box)[0].min()
        inside = ((box >= wall[:2]) & (box <= wall[2:])).all(axis=1).any()
        if gap > 0:
            assert not inside
            assert gap <= sampled + 1e-12 and sampled - gap < 4e-3  # sampling spacing: under 4 mm
        else:
            assert inside or sampled < 4e-3  # overlap: a box point inside, or the outlines meet
