"""The committed Pinocchio fixture is what Pinocchio computes on the shipped URDF today."""

from __future__ import annotations

import json

import numpy as np
import make_robot_fixture as mrf


def test_committed_fixture_is_reproduced_by_pinocchio():
    committed = json.loads(mrf.OUT.read_text())
    fresh = mrf.build(committed["seed"], len(committed["samples"]))
    assert fresh["urdf_sha256"] == committed["urdf_sha256"], "URDF changed: rerun python/tools/make_robot_fixture.py"
    assert fresh["joint_names"] == committed["joint_names"]
    for a, b in zip(fresh["samples"], committed["samples"]):
        for key in ("q", "world_from_tool", "jacobian", "gravity_nm", "rnea_nm"):
            np.testing.assert_allclose(np.asarray(a[key]), np.asarray(b[key]), rtol=0, atol=1e-12, err_msg=key)


def test_fixture_covers_the_joint_ranges():
    committed = json.loads(mrf.OUT.read_text())
    q = np.array([s["q"] for s in committed["samples"]])
    assert q.shape == (100, 8)
    # Random within the limits: every joint spans most of its range.
    span = q.max(axis=0) - q.min(axis=0)
    assert np.all(span > 0.5), span
