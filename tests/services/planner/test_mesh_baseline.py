"""The mesh baseline (section IV-A) on synthetic depth: connected paths to the bottom band of their piece."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from services.planner.mesh_baseline import build_hair_mesh, plan_mesh_path
from services.planner.plan_result import PlanError

from .conftest import KINECT_K, sphere_depth


@pytest.fixture(scope="module")
def head():
    depth = sphere_depth()
    ys = np.mgrid[0:480, 0:640][0]
    mask = (depth > 0) & (ys < 300)
    return depth, mask


def path_length(points: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def test_path_is_connected_and_reaches_the_bottom_band(head) -> None:
    depth, mask = head
    mesh = build_hair_mesh(depth, mask, KINECT_K, stride=4, bottom_band=0.1)
    goal_rows = mesh.pixels[mesh.goal, 1]
    for start in [(320.0, 150.0), (250.0, 200.0), (400.0, 170.0)]:
        pixels, points = plan_mesh_path(mesh, start)
        assert np.hypot(*(pixels[0] - start)) <= 2 * 4
        assert pixels[-1, 1] >= goal_rows.min()  # ends in the lowest band of image rows
        ids = [int(mesh.vertex_grid[int(y) // 4, int(x) // 4]) for x, y in pixels]
        assert all(mesh.graph.has_edge(a, b) for a, b in zip(ids[:-1], ids[1:]))
        assert pixels[-1, 1] > pixels[0, 1] + 50
        assert points.shape == (len(pixels), 3)


def test_astar_path_is_a_shortest_path() -> None:
    # A plane with a bar of depth behind it: the path must go round the bar's left end, where a
    # greedy search (an inadmissible heuristic) would first run down into the bar.
    depth = np.full((240, 320), 0.6)
    depth[100:112, 40:260] = 0.9
    mesh = build_hair_mesh(depth, depth > 0, KINECT_K, stride=4)
    graph = mesh.graph.copy()
    graph.remove_node(-1)
    to_goal = nx.multi_source_dijkstra_path_length(graph, set(mesh.goal.tolist()), weight="weight")
    for start in [(120.0, 60.0), (200.0, 40.0), (60.0, 96.0)]:
        pixels, points = plan_mesh_path(mesh, start)
        source = int(mesh.vertex_grid[int(pixels[0, 1]) // 4, int(pixels[0, 0]) // 4])
        assert path_length(points) == pytest.approx(to_goal[source], rel=1e-9)


def test_goal_band_uses_the_base_frame_when_given(head) -> None:
    depth, mask = head
    # Camera upside down: image-down is base-up, so "the bottom" is at the top of the image.
    t_base_cam = np.eye(4)
    t_base_cam[:3, :3] = np.diag([-1.0, 1.0, -1.0]) @ np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]])
    mesh = build_hair_mesh(depth, mask, KINECT_K, t_base_cam=t_base_cam)
    assert mesh.in_base_frame
    pixels, points = plan_mesh_path(mesh, (320.0, 250.0))
    assert pixels[-1, 1] < pixels[0, 1] - 50  # went up the image = down in the base frame
    z = mesh.points[:, 2]
    assert points[-1, 2] <= z.min() + 0.1 * (z.max() - z.min())


def test_depth_jump_cuts_the_mesh_and_each_piece_has_its_own_bottom() -> None:
    depth = np.full((240, 320), 0.6)
    depth[120:] = 0.9  # the lower half is 30 cm further: no surface joins the two
    mask = np.ones((240, 320), bool)
    mesh = build_hair_mesh(depth, mask, KINECT_K, stride=4)
    upper = mesh.pixels[:, 1] < 120
    # The cut: two pieces, split at the jump, no edge across it.
    assert len(set(mesh.piece.tolist())) == 2
    assert len(set(mesh.piece[upper].tolist())) == 1 and not set(mesh.piece[upper]) & set(mesh.piece[~upper])
    assert not any(upper[a] != upper[b] for a, b in mesh.graph.edges if -1 not in (a, b))
    # Vertex rows run 0..116 above the jump and 120..236 below it, on the stride-4 lattice.
    for start, top, bottom in [((160.0, 50.0), 0, 116), ((160.0, 150.0), 120, 236)]:
        pixels, _ = plan_mesh_path(mesh, start)
        assert np.all((pixels[:, 1] >= top) & (pixels[:, 1] <= bottom))  # stays in its piece
        assert pixels[-1, 1] >= bottom - 0.1 * (bottom - top)  # and reaches that piece's bottom
        assert pixels[-1, 1] > start[1] + 40


def test_start_without_depth_and_empty_depth() -> None:
    depth = np.full((120, 160), 0.6)
    depth[:, :80] = 0.0
    mesh = build_hair_mesh(depth, np.ones((120, 160), bool), KINECT_K)
    with pytest.raises(PlanError) as err:
        plan_mesh_path(mesh, (40.0, 60.0))
    assert err.value.reason == "no_depth_at_start"
    with pytest.raises(PlanError) as err:
        build_hair_mesh(np.zeros((120, 160)), np.ones((120, 160), bool), KINECT_K)
    assert err.value.reason == "no_hair_depth"
