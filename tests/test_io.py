"""Serialisation helpers that keep generated files identical across machines."""

from __future__ import annotations

import numpy as np

from rndf.io import stable_round
from rndf.objects.meshio import obj_text


def test_stable_round_turns_signed_zero_into_plain_zero():
    values = np.array([-1e-18, 1e-18, -0.0, -0.04000000001, 0.5])
    out = stable_round(values, 7)
    assert not np.signbit(out[:3]).any()
    np.testing.assert_array_equal(out[3:], [-0.04, 0.5])


def test_obj_text_is_the_same_whichever_side_of_zero_a_coordinate_lands():
    faces = np.array([[0, 1, 2]])
    a = np.array([[0.0, 1e-17, 0.1], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
    b = a.copy()
    b[0, 1] = -1e-17
    assert obj_text([(a, faces)]) == obj_text([(b, faces)])
    assert "-0.0000000" not in obj_text([(b, faces)])
