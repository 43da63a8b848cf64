"""Oriented-box overlap (SAT) against hand cases and a slow polygon reference."""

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


def _segments_intersect(p1, p2, q1, q2):
    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    d1, d2 = cross(q1, q2, p1), cross(q1, q2, p2)
    d3, d4 = cross(p1, p2, q1), cross(p1, p2, q2)
    return (d1 * d2 < 0) and (d3 * d4 < 0)


def _inside(point, corners):
    signs = []
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        signs.append((b[0] - a[0]) * (point[1] - a[1]) - (b[1] - a[1]) * (point[0] - a[0]))
    return all(s > 0 for s in signs)


def reference_overlap(box1, box2):
    """Slow reference: corners inside the other polygon or crossing edges."""
    c1, c2 = box_corners(*box1), box_corners(*box2)
    grid = np.linspace(-0.95, 0.95, 9)
    for inner, outer in ((box1, c2), (box2, c1)):
        x, y, h, length, width = inner
        for a in grid:
            for b in grid:
                px = x + a * length / 2 * np.cos(h) - b * width / 2 * np.sin(h)
                py = y + a * length / 2 * np.sin(h) + b * width / 2 * np.cos(h)
                if _inside((px, py), outer):
                    return True
    if any(_inside(p, c2) for p in c1) or any(_inside(p, c1) for p in c2):
        return True
    return any(
        _segments_intersect(c1[i], c1[(i + 1) % 4], c2[j], c2[(j + 1) % 4])
        for i in range(4)
        for j in range(4)
    )


box = st.tuples(
    st.floats(-6, 6), st.floats(-6, 6), st.floats(-3.2, 3.2), st.floats(0.5, 6), st.floats(0.5, 3)
)


@settings(max_examples=400, deadline=None)
@given(box, box)
def test_matches_polygon_reference(b1, b2):
    fast = bool(boxes_overlap(*b1, *b2))
    slow = reference_overlap(b1, b2)
    if fast != slow:
        # only boxes within rounding of touching may disagree
        shrunk = (*b2[:3], b2[3] * 0.999, b2[4] * 0.999)
        grown = (*b2[:3], b2[3] * 1.001, b2[4] * 1.001)
        assert reference_overlap(b1, grown) != reference_overlap(b1, shrunk)


def test_to_frame():
    x, y = to_frame(1.0, 1.0, np.pi / 2, np.array([1.0, 0.0]), np.array([3.0, 1.0]))
    np.testing.assert_allclose(x, [2.0, 0.0], atol=1e-12)  # straight ahead
    np.testing.assert_allclose(y, [0.0, 1.0], atol=1e-12)  # to the left
