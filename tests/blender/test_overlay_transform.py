"""The overlay's placement math without bpy: object cameras, the Beside shift, the Over depth bias."""

import numpy as np
import pytest

from adf_addon.blender.overlay import transform
from adf_addon.shading import camera as cam
from adf_addon.shading.errors import CameraError


def _world(scale=(1.0, 1.0, 1.0), shift=(0.0, 0.0, 0.0)):
    m = np.diag([*scale, 1.0])
    m[:3, 3] = shift
    return m


def _ndc_z(projection, view, point):
    c = projection @ view @ np.append(point, 1.0)
    return c[2] / c[3]


def test_object_camera_maps_local_points_like_the_world_matrix():
    view = cam.look_at((3.0, -5.0, 2.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    projection = cam.perspective(40.0, 1.0, 0.1, 100.0)
    world = _world((1.5, -0.7, 2.0), (0.3, 0.1, -0.2))
    c = transform.object_camera(view, projection, world)
    p = np.array([0.2, -0.4, 0.9, 1.0])
    assert np.allclose(c.projection @ c.view @ p, projection @ view @ world @ p)
    # A mirroring world matrix flips the winding the draw must cull by.
    u2c = cam.u_to_clip(c, np.zeros(3), 1.0)
    assert np.sign(np.linalg.det(u2c)) == -np.sign(np.linalg.det(cam.u_to_clip(cam.Camera(view, projection),
                                                                               np.zeros(3), 1.0)))


def test_zero_scale_cannot_be_drawn():
    with pytest.raises(CameraError):
        transform.object_camera(np.eye(4), cam.perspective(40.0, 1.0, 0.1, 10.0), _world((1.0, 0.0, 1.0)))


def test_beside_shift_is_1_2_world_widths_along_x():
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-2, 2) for z in (0, 1)], dtype=float)
    world = _world((-0.5, 1.0, 1.0), (4.0, 0.0, 0.0))  # mirrored: the world width is still 1.0
    moved = transform.beside_matrix(world, corners)
    assert np.allclose(moved[:3, :3], world[:3, :3])
    assert moved[0, 3] == pytest.approx(4.0 + transform.BESIDE_SHIFT * 1.0)
    assert transform.max_scale(_world((0.5, -3.0, 2.0))) == pytest.approx(3.0)


@pytest.mark.parametrize("ortho", [False, True])
def test_depth_bias_equals_the_world_distance_at_the_object(ortho):
    view = cam.look_at((0.0, -8.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    projection = cam.orthographic(3.0, 1.0, 0.5, 50.0) if ortho else cam.perspective(40.0, 1.0, 0.1, 100.0)
    assert transform.near_distance(projection) == pytest.approx(0.5 if ortho else 0.1)
    biased = transform.depth_biased(projection, view, np.eye(4), np.zeros(3), 0.05)
    centre, nearer = np.zeros(3), np.array([0.0, -0.05, 0.0])
    assert _ndc_z(biased, view, centre) == pytest.approx(_ndc_z(projection, view, nearer), abs=1e-6)
    # x and y do not move: the picture stays where it was.
    p = np.array([0.7, 0.3, -0.4, 1.0])
    a, b = projection @ view @ p, biased @ view @ p
    assert np.allclose(a[[0, 1, 3]], b[[0, 1, 3]])
