"""Recognition by nearest style, and the trimming of artificial first frames."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest

from eigenmotion import load_motion
from eigenmotion.pipelines import learn
from eigenmotion.recognition import StyleClassifier, frame_labels, leave_one_trial_out, segment_labels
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


def _ramp(n, seed=0, noise=0.8):
    """Styles moving from the 'walk' cluster at 0 to the 'run' cluster at 4 (along one axis)
    in the middle third, with noise that makes nearest labels flicker near the midpoint."""
    rng = np.random.default_rng(seed)
    x = np.clip((np.arange(n) / n - 1 / 3) * 3, 0, 1) * 4.0
    return np.stack([x + rng.normal(size=n) * noise, rng.normal(size=n) * 0.1], axis=1)


def test_segmentation_through_a_transition_has_one_switch():
    clf = StyleClassifier(
        np.array([[0.0, 0.0], [0.5, 0.0], [4.0, 0.0], [3.5, 0.0]]), ["walk", "walk", "run", "run"], np.ones(2)
    )
    alpha = _ramp(90)
    nearest = [clf.predict(a).label for a in alpha]
    flips = sum(a != b for a, b in pairwise(nearest))
    assert flips >= 3  # frame by frame the label flickers
    segs = segment_labels(clf, alpha, fps=30.0)
    assert [s.label for s in segs] == ["walk", "run"]
    assert segs[0].start == 0 and segs[-1].end == 90 and abs(segs[0].end - 45) <= 6
    assert len(frame_labels(segs)) == 90
    # the switching cost is in seconds: the same motion at 120 frames/s switches at the same time
    fast = segment_labels(clf, np.repeat(alpha, 4, axis=0), fps=120.0)
    assert [s.label for s in fast] == ["walk", "run"] and abs(fast[0].end / 4 - segs[0].end) <= 2
    # a lone outlier frame is no segment of its own
    blip = np.zeros((60, 2))
    blip[30] = [4.0, 0.0]
    assert [s.label for s in segment_labels(clf, blip, fps=30.0)] == ["walk"]
    with pytest.raises(ValueError, match="NaN"):
        segment_labels(clf, np.full((3, 2), np.nan), fps=30.0)
    with pytest.raises(ValueError, match="1 coefficients per frame; the classifier needs 2"):
        segment_labels(clf, np.zeros((3, 1)), fps=30.0)


def _clusters(seed=0):
    """Styles of 4 subjects (2 trials each, 3 motions per trial) around well separated centres."""
    rng = np.random.default_rng(seed)
    centres = {"a": [0, 0], "b": [4, 0], "c": [0, 4], "d": [4, 4]}
    alpha, labels, trials = [], [], []
    for lab, c in centres.items():
        for trial in range(2):
            for _ in range(3):
                alpha.append(np.array(c, float) + rng.normal(0, 0.3, 2))
                labels.append(lab)
                trials.append(f"{lab}{trial}")
    return np.array(alpha), labels, trials


def test_reject_threshold_separates_known_trials_from_strangers():
    from eigenmotion.recognition import UNKNOWN, calibrate_styles

    alpha, labels, trials = _clusters()
    cal = calibrate_styles(alpha, np.ones(2), labels, trials)
    assert cal.known.max() < cal.threshold < cal.unknown.min()  # separable: no error on the training data
    assert len(cal.unknown) == len(cal.known) == len(alpha)
    clf = StyleClassifier(alpha, labels, np.ones(2), reject=cal.threshold)
    assert clf.predict(np.array([0.2, -0.1])).label == "a"
    far = clf.predict(np.array([2.0, 2.0]))  # between all clusters: nobody we know
    assert far.label == UNKNOWN and far.nearest in "abcd"
    assert StyleClassifier(alpha, labels, np.ones(2)).predict(np.array([2.0, 2.0])).label != UNKNOWN


def test_reject_without_repeated_trials_uses_the_stranger_distances():
    from eigenmotion.recognition import calibrate_styles

    alpha, labels, _ = _clusters()
    cal = calibrate_styles(alpha, np.ones(2), labels, [f"t{i}" for i in range(len(alpha))])
    assert len(cal.known) == len(alpha)  # every motion its own trial, but each label has others
    one = calibrate_styles(alpha, np.ones(2), labels, labels)  # one trial per label: no known distances
    assert len(one.known) == 0 and one.threshold == pytest.approx(np.quantile(one.unknown, 0.1))
    assert calibrate_styles(alpha[:6], np.ones(2), labels[:6], trials_of(labels[:6])).threshold is None


def trials_of(labels):
    return [f"{lab}0" for lab in labels]


@pytest.mark.slow
def test_held_out_subjects_are_unknown():
    """A walk model of subjects 02, 06, 07, 08 (9 trials): held-out trials of 07 and 08 are
    recognised, subjects 35 and 10 (never seen) are unknown."""
    from eigenmotion.cycles import detect_cycles
    from eigenmotion.models import normalise, prepare_trial
    from eigenmotion.recognition import UNKNOWN

    names = ("02_01", "02_02", "06_01", "07_01", "07_02", "07_09", "08_01", "08_02", "08_03")
    model, _ = learn([bundled(n) for n in names], "walk")
    clf = StyleClassifier.from_model(model, reject=True)

    def labels(trial):
        canon = prepare_trial(load_motion(bundled(trial))).motion
        return {
            clf.predict(model.pca.project(normalise(canon, c, model.key_phases, model.n_samples, True)[0])).label
            for c in detect_cycles(canon)
        }

    assert labels("07_10") == {"07"} and labels("08_06") == {"08"}
    assert labels("35_01") == {UNKNOWN} and labels("10_04") == {UNKNOWN}
