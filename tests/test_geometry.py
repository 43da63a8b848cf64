"""Oriented-box overlap (SAT) against hand cases and a polygon-clipping reference."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from emdp_drive.geometry import box_corners, boxes_overlap, to_frame


def test_hand_cases():
    # two 4 x 2 boxes side by side along x: centres 3.9 m apart overlap, 4.1 m apart do not
    assert boxes_overlap(0, 0, 0, 4, 2, 3.9, 0, 0, 4, 2)
    assert not boxes_overlap(0, 0, 0, 4, 2, 4.1, 0, 0, 4, 2)
    # rotated 90 degrees: the other box is 2 long in x now, so 3.1 m apart is clear
    assert not boxes_overlap(0, 0, 0, 4, 2, 3.1, 0, np.pi / 2, 4, 2)
    assert boxes_overlap(0, 0, 0, 4, 2, 2.9, 0, np.pi / 2, 4, 2)
    # a diamond (45 degrees) near a corner: separated only by its own axis
    assert not boxes_overlap(0, 0, 0, 2, 2, 2.3, 2.3, np.pi / 4, 2, 2)
    assert boxes_overlap(0, 0, 0, 2, 2, 1.6, 1.6, np.pi / 4, 2, 2)


def test_broadcasts_ego_against_many():
    others_x = np.array([[1.0, 10.0, -3.0]])
    out = boxes_overlap(np.zeros((1, 1)), 0, 0, 4.0, 2.0, others_x, 0.0, 0.0, 4.0, 2.0)
    assert out.tolist() == [[True, False, True]]


def _clip(polygon, a, b):
    """The part of a convex ``polygon`` (list of points) left of the directed line a -> b."""

    def side(p):
        return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])

    out = []
    for k, p in enumerate(polygon):
        q = polygon[(k + 1) % len(polygon)]
        sp, sq = side(p), side(q)
        if sp >= 0:
            out.append(p)
        if sp * sq < 0:  # the edge crosses the line: add the crossing point
            t = sp / (sp - sq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def intersection_area(box1, box2):
    """Slow reference [m^2]: the area of the two boxes' intersection (Sutherland-Hodgman)."""
    polygon = [tuple(p) for p in box_corners(*box1)]  # counter-clockwise
    corners = box_corners(*box2)
    for k in range(4):
        polygon = _clip(polygon, corners[k], corners[(k + 1) % 4])
        if not polygon:
            return 0.0
    xs, ys = np.array(polygon).T
    return 0.5 * abs(float(np.dot(xs, np.roll(ys, -1)) - np.dot(ys, np.roll(xs, -1))))


def test_intersection_area_reference_by_hand():
    assert intersection_area((0, 0, 0, 2, 2), (1, 1, 0, 2, 2)) == 1.0  # a quarter each way
    assert intersection_area((0, 0, 0, 2, 2), (3, 0, 0, 2, 2)) == 0.0
    np.testing.assert_allclose(intersection_area((0, 0, 0.3, 4, 2), (0, 0, 0.3, 4, 2)), 8.0)


box = st.tuples(
    st.floats(-6, 6), st.floats(-6, 6), st.floats(-3.2, 3.2), st.floats(0.5, 6), st.floats(0.5, 3)
)


@settings(max_examples=400, deadline=None)
@given(box, box)
def test_matches_polygon_reference(b1, b2):
    fast = bool(boxes_overlap(*b1, *b2))
    area = intersection_area(b1, b2)
    # positive-depth overlap <=> an intersection of positive area; boxes within rounding of
    # touching (area ~ 0) may go either way
    if area > 1e-9:
        assert fast, (b1, b2, area)
    elif fast:  # an overlap of no area: only within rounding of touching
        shrunk = (*b2[:3], b2[3] * (1 - 1e-6), b2[4] * (1 - 1e-6))
        assert not boxes_overlap(*b1, *shrunk), (b1, b2)


def test_to_frame():
    x, y = to_frame(1.0, 1.0, np.pi / 2, np.array([1.0, 0.0]), np.array([3.0, 1.0]))
    np.testing.assert_allclose(x, [2.0, 0.0], atol=1e-12)  # straight ahead
    np.testing.assert_allclose(y, [0.0, 1.0], atol=1e-12)  # to the left
