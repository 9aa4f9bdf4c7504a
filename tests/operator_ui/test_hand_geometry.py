"""The display FK of the hand against PyBullet's link poses."""

from __future__ import annotations

import numpy as np
import pybullet
import pytest
import trimesh

from assets import asset_path
from operator_ui.errors import UrdfModelError
from operator_ui.hand_geometry import HandGeometry
from operator_ui.urdf_model import UrdfModel
from sim.grasp_command import joints_from_pulses
from sim.hand_spec import ALL_JOINT_NAMES, ALL_LINK_NAMES, FLEX_PULSE_MAX, PALM
from sim.transforms import invert, se3_from_pybullet


@pytest.fixture(scope="module")
def geometry() -> HandGeometry:
    return HandGeometry()


@pytest.fixture(scope="module")
def bullet():
    client = pybullet.connect(pybullet.DIRECT)
    hand = pybullet.loadURDF(
        str(asset_path("hand", "dhand5st.urdf")), useFixedBase=True, physicsClientId=client
    )
    index = {}
    for j in range(pybullet.getNumJoints(hand, physicsClientId=client)):
        info = pybullet.getJointInfo(hand, j, physicsClientId=client)
        index[info[1].decode()] = j
        index[info[12].decode()] = j
    yield client, hand, index
    pybullet.disconnect(client)


def _bullet_palm_T_links(bullet, q: np.ndarray, links: tuple[str, ...]) -> np.ndarray:
    client, hand, index = bullet
    for name, value in zip(ALL_JOINT_NAMES, q, strict=True):
        pybullet.resetJointState(hand, index[name], float(value), physicsClientId=client)
    position, xyzw = pybullet.getBasePositionAndOrientation(hand, physicsClientId=client)
    dynamics = pybullet.getDynamicsInfo(hand, -1, physicsClientId=client)
    world_T_palm = se3_from_pybullet(position, xyzw) @ invert(
        se3_from_pybullet(dynamics[3], dynamics[4])
    )
    out = []
    for link in links:
        if link == "palm":
            out.append(np.eye(4))
            continue
        state = pybullet.getLinkState(
            hand, index[link], computeForwardKinematics=True, physicsClientId=client
        )
        out.append(invert(world_T_palm) @ se3_from_pybullet(state[4], state[5]))
    return np.array(out)


def test_links_and_shapes(geometry: HandGeometry) -> None:
    assert geometry.link_names == ALL_LINK_NAMES
    palm = geometry.visuals[0]
    np.testing.assert_allclose(
        palm.vertices.min(0), [-PALM.width / 2, -PALM.length / 2, -PALM.thickness], atol=1e-7
    )
    for rounded, box in zip(geometry.visuals, geometry.model.visuals, strict=True):
        # Rounded display shapes fill the URDF box's bounds exactly, with more than its 12
        # triangles, and stay inside it (no corner pokes out).
        assert rounded.faces.shape[0] > 12 and box.faces.shape == (12, 3)
        np.testing.assert_allclose(rounded.vertices.min(0), box.vertices.min(0), atol=1e-6)
        np.testing.assert_allclose(rounded.vertices.max(0), box.vertices.max(0), atol=1e-6)
        corner = box.vertices.max(0)
        assert np.linalg.norm(rounded.vertices - corner, axis=1).min() > 1e-4
        # A closed surface facing outward (the viewer culls back faces), and few triangles: a
        # software renderer pays for each in every frame, for every drawn ghost.
        shape = trimesh.Trimesh(rounded.vertices, rounded.faces, process=False)
        assert shape.is_watertight and shape.is_winding_consistent and shape.volume > 0
        assert rounded.faces.shape[0] <= 128


def test_fk_matches_pybullet_for_random_configurations(geometry: HandGeometry, bullet) -> None:
    rng = np.random.default_rng(7)
    lower = np.zeros(len(ALL_JOINT_NAMES))
    upper = np.array([1.0] * len(ALL_JOINT_NAMES))
    q = rng.uniform(lower - 0.3, upper + 0.3, size=(12, len(ALL_JOINT_NAMES)))
    ours = geometry.palm_T_links(q)
    assert ours.shape == (12, len(geometry.link_names), 4, 4)
    for i in range(len(q)):
        theirs = _bullet_palm_T_links(bullet, q[i], geometry.link_names)
        np.testing.assert_allclose(ours[i], theirs, atol=1e-6)
    np.testing.assert_allclose(geometry.palm_T_links(q[3]), ours[3])


def test_fk_by_name_and_from_pulses(geometry: HandGeometry, bullet) -> None:
    joints = joints_from_pulses([FLEX_PULSE_MAX, 1500, 0, 3000, 750, 1500, 0])
    assert set(joints) == set(ALL_JOINT_NAMES)
    ours = geometry.palm_T_links_by_name([joints])[0]
    theirs = _bullet_palm_T_links(bullet, geometry.joint_vector(joints), geometry.link_names)
    np.testing.assert_allclose(ours, theirs, atol=1e-6)
    open_hand = joints_from_pulses([0] * 7)
    assert all(v == 0.0 for v in open_hand.values())
    with pytest.raises(ValueError, match="expected 7 pulses"):
        joints_from_pulses([0] * 6)


def test_unsupported_urdf_is_rejected() -> None:
    text = (
        '<robot name="r"><link name="a"/><link name="b"/>'
        '<joint name="j" type="prismatic"><parent link="a"/><child link="b"/></joint></robot>'
    )
    with pytest.raises(UrdfModelError, match="not supported"):
        UrdfModel(text)
