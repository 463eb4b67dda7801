"""Errors a Python user reads are sentences, never Rust's Debug form (``Some(…)``,
``None``, ``[2, 3]`` for a shape, field dumps): a vector environment given actions of
the wrong shape, and a Python estimator whose covariance has the wrong shape."""

from __future__ import annotations

import re

import numpy as np
import pytest

import agvlab

DEBUG = re.compile(r"Some\(|None|Ok\(|Err\(|\w+ \{ \w+:|[A-Z][a-z]+[A-Z]\w* \{")


def test_actions_of_the_wrong_shape_are_named_as_python_writes_shapes():
    pytest.importorskip("gymnasium")
    import agvlab.gym as ag

    venv = ag.TrackingVectorEnv(2, "car_path_3", world__world__duration_s=0.5, threads=1)
    venv.reset(seed=1)
    with pytest.raises(ValueError) as e:
        venv.step(np.zeros((2, 3), dtype=np.float32))
    message = str(e.value)
    assert "got shape (2, 3) and 2 seeds" in message, message
    assert not DEBUG.search(message), message
    venv.close()


class BadCovariance:
    """An estimator that holds the reference's start and answers a 2×3 covariance."""

    def __init__(self):
        self.x = None

    def reset(self, x0):
        self.x = np.array(x0, dtype=float)

    def correct(self, measurements):
        pass

    def predict(self, u, dt):
        pass

    def estimate(self):
        return self.x

    def covariance(self):
        return np.zeros((2, 3))


def test_a_covariance_of_the_wrong_shape_is_named_in_a_sentence():
    s = agvlab.load("car_path_3", world__world__duration_s=0.5)
    r = agvlab.run(s, estimator=BadCovariance(), plant="model")
    assert r.outcome == "estimator_failed", r.summary["outcome"]
    message = r.summary["outcome"]["message"]
    assert "returned a 2×3 array, not 6×6" in message, message
    assert not DEBUG.search(message), message
