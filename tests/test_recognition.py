"""Recognition by nearest style, and the trimming of artificial first frames."""

from __future__ import annotations

import numpy as np
import pytest

from eigenmotion import load_motion
from eigenmotion.models import learn
from eigenmotion.recognition import StyleClassifier, leave_one_trial_out
from tests.conftest import bundled


def test_classifier_picks_the_nearest_in_prior_units():
    clf = StyleClassifier(np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 1.0]]), ["a", "b", "c"], np.array([10.0, 1.0]))
    # in prior units the point (8, 0.3) is (0.8, 0.3): 0.36 from b, 0.85 from a, 1.06 from c;
    # in raw units c (8.0) and a (8.01) would be nearly tied
    pred = clf.predict(np.array([8.0, 0.3]))
    assert pred.label == "b"
    assert [lab for lab, _ in pred.ranking] == ["b", "a", "c"]
    assert pred.distance == pytest.approx(np.hypot(0.2, 0.3))


@pytest.fixture(scope="module")
def two_subjects():
    trials = [bundled(n) for n in ("07_01", "07_02", "07_09", "08_01", "08_02", "08_03")]
    return learn(trials, "walk")


def test_identity_from_style_beats_chance(two_subjects):
    _, report = two_subjects
    res = leave_one_trial_out(report, n_components=5)
    assert res["motions"] >= 6
    assert res["accuracy"] > 0.75  # two subjects: chance is 0.5


def test_leading_rest_pose_blend_is_trimmed():
    daz = load_motion(bundled("07_03"))
    trimmed = daz.without_leading_rest_frame()
    assert 1 <= len(daz) - len(trimmed) <= 10
    steps = np.linalg.norm(np.diff(trimmed.positions()[:10], axis=0), axis=-1).max(1)
    assert steps.max() < 0.05
    amc = load_motion(bundled("07_01"))
    assert len(amc.without_leading_rest_frame()) == len(amc)
