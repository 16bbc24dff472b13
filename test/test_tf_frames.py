"""The TF tree: one tree rooted at ``building`` that reaches every frame a contract message is
stamped in, with the car and counterweight where the shaft geometry puts them."""

from __future__ import annotations

import numpy as np

from liftsim_ros import contract, tf
from liftsim_ros.physics.config import default_case_path, load_lift_case
from liftsim_ros.physics.geometry import ShaftGeometry


def _positions(transforms: list[tf.Transform]) -> dict[str, np.ndarray]:
    """Every frame's origin in the root frame (all rotations are identity here: checked)."""
    parent = {t.child: t for t in transforms}
    assert len(parent) == len(transforms), "a frame has two parents"
    roots = {t.parent for t in transforms} - set(parent)
    assert roots == {tf.FRAME_BUILDING}, roots
    out = {tf.FRAME_BUILDING: np.zeros(3)}

    def pos(frame: str, depth: int = 0) -> np.ndarray:
        assert depth < 20, "a cycle in the tree"
        if frame not in out:
            t = parent[frame]
            assert t.rotation == (0.0, 0.0, 0.0, 1.0)
            out[frame] = pos(t.parent, depth + 1) + np.array(t.translation_m)
        return out[frame]

    for frame in parent:
        pos(frame)
    return out


def test_tree_reaches_every_contract_frame_and_places_the_car() -> None:
    case = load_lift_case(default_case_path())
    geo = tf.FrameGeometry.of(case)
    shaft = ShaftGeometry(case.installation.geometry)
    h = 0.75 * case.installation.geometry.travel_m
    sway = (0.3, -0.12)
    frames = _positions(tf.static_transforms(geo) + tf.dynamic_transforms(geo, h, sway))
    used = {f for t in contract.TOPICS for f in t.frame.split(", ") if f != "-"}
    assert used and used <= set(frames), used - set(frames)
    big_h = case.installation.building.height_m
    np.testing.assert_allclose(frames["hoistway"], [0.0, 0.0, -big_h])
    np.testing.assert_allclose(frames["car"], [0.0, 0.0, h - big_h])
    np.testing.assert_allclose(frames["counterweight"], [tf.CW_X_M, 0.0, shaft.cw_height_m(h) - big_h])
    np.testing.assert_allclose(frames["machine_room"], [0.3, -0.12, 0.0])
    np.testing.assert_allclose(frames["building_accel"], frames["machine_room"])
    np.testing.assert_allclose(frames["car_imu"], frames["car"])


def test_counterweight_line_is_the_markers() -> None:
    from liftsim_ros.io import messages as m

    markers = m.rope_markers_msg(0, np.zeros((4, 3)), np.zeros((2, 4, 3)), 10.0, 20.0).markers
    cw_cube = next(mk for mk in markers if mk.id == 11)
    assert cw_cube.pose.position.x == tf.CW_X_M
    assert {mk.header.frame_id for mk in markers} == {tf.FRAME_HOISTWAY}
