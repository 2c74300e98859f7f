"""The mesh-based baseline of the paper's section IV-A: shortest paths down a mesh of the hair.

The paper triangulates the hair's point cloud with PCL's greedy triangulation, then runs A* from
a start vertex to "any point in the bottom portion of the hair mesh", with Euclidean edge costs
and the straight-line distance to the bottom as the heuristic. The Kinect's cloud is organised
(one point per pixel), so here the mesh is the grid triangulation of the hair's valid depth
pixels on a `stride` lattice: each lattice square gives two triangles, kept only if all three
corners have depth and no edge is longer than `max_edge_ratio` times the lattice spacing at that
depth (a depth jump is a hole, not a surface).

Depth jumps cut the mesh into pieces (locks standing off the head, hair in front of an ear: a
median of 11 pieces per frame on the eval-paths set). The goal is the bottom of the start's own
piece: its vertices in the lowest `bottom_band` fraction of that piece's height, by base-frame z
when T_base_cam is given, by image row (largest y) otherwise. A goal in the lowest band of the
whole mesh instead failed 40 % of the study's starts, whose piece did not reach it. A* runs to a
virtual node joined to every goal vertex at zero cost; its heuristic, the straight-line distance
to the nearest goal vertex of the start's piece, is admissible and consistent (the only goals the
start can reach are its piece's), so the path is a shortest one (tested against Dijkstra).

Units: depth in metres, K 3x3 pixels, T_base_cam 4x4 (camera frame -> base frame), points in
metres; pixel coordinates (x right, y down).
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np

from common.geometry import back_project
from services.planner.plan_result import PlanError

_GOAL = -1  # the virtual node every goal vertex joins


@dataclass(frozen=True)
class HairMesh:
    """pixels (N, 2) float64 (x, y); points (N, 3) float64 metres (base frame if in_base_frame,
    else camera frame); triangles (M, 3) int vertex ids; piece (N,) int the connected piece of
    each vertex, -1 for one in no triangle; goal (G,) int vertex ids of every piece's bottom band;
    graph: networkx Graph over vertex ids (edge attribute "weight" = length in metres) plus the
    virtual goal node; vertex_grid (ceil(H/stride), ceil(W/stride)) int, -1 where no vertex."""

    pixels: np.ndarray
    points: np.ndarray
    triangles: np.ndarray
    piece: np.ndarray
    goal: np.ndarray
    graph: nx.Graph
    vertex_grid: np.ndarray
    stride: int
    in_base_frame: bool


def build_hair_mesh(
    depth_m: np.ndarray,
    mask: np.ndarray,
    k: np.ndarray,
    t_base_cam: np.ndarray | None = None,
    stride: int = 4,
    max_edge_ratio: float = 4.0,
    bottom_band: float = 0.1,
) -> HairMesh:
    """Triangulate the hair's organised point cloud (see the module docstring).

    depth_m: (H, W) float depth in metres, 0 or NaN = none. mask: (H, W) bool, True = hair.
    Raises PlanError("no_hair_depth") when no triangle survives.
    """
    depth = np.nan_to_num(np.asarray(depth_m, np.float64))[::stride, ::stride]
    valid = np.asarray(mask, bool)[::stride, ::stride] & (depth > 0)
    gh, gw = valid.shape
    ys, xs = np.mgrid[0:gh, 0:gw] * stride
    grid_ids = np.full(valid.shape, -1, np.int64)
    grid_ids[valid] = np.arange(int(valid.sum()))
    cam = back_project(np.stack([xs, ys], axis=-1).astype(np.float64), depth, np.asarray(k, float))
    # Per-vertex tolerance: lattice spacing at that depth times the ratio.
    tol = max_edge_ratio * stride * depth / min(k[0][0], k[1][1])

    def tri(a: tuple[slice, slice], b: tuple[slice, slice], c: tuple[slice, slice]) -> np.ndarray:
        ok = valid[a] & valid[b] & valid[c]
        for p, q in ((a, b), (b, c), (c, a)):
            ok &= np.linalg.norm(cam[p] - cam[q], axis=-1) <= np.maximum(tol[p], tol[q])
        return np.stack([grid_ids[a][ok], grid_ids[b][ok], grid_ids[c][ok]], axis=1)

    s00, s01 = (slice(0, -1), slice(0, -1)), (slice(0, -1), slice(1, None))
    s10, s11 = (slice(1, None), slice(0, -1)), (slice(1, None), slice(1, None))
    triangles = np.concatenate([tri(s00, s01, s10), tri(s01, s11, s10)])
    if len(triangles) == 0:
        raise PlanError("no_hair_depth", "no part of the hair has depth enough to mesh")

    points = cam[valid]
    if t_base_cam is not None:
        t = np.asarray(t_base_cam, np.float64)
        points = points @ t[:3, :3].T + t[:3, 3]
    pixels = np.stack([xs[valid], ys[valid]], axis=1).astype(np.float64)
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    lengths = np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1)
    graph = nx.Graph()
    graph.add_weighted_edges_from(zip(edges[:, 0].tolist(), edges[:, 1].tolist(), lengths.tolist()))

    piece = np.full(len(points), -1, np.int64)
    for label, ids in enumerate(nx.connected_components(graph)):
        piece[list(ids)] = label
    used = np.flatnonzero(piece >= 0)
    height = points[used, 2] if t_base_cam is not None else -pixels[used, 1]
    low = np.full(piece.max() + 1, np.inf)
    high = np.full(piece.max() + 1, -np.inf)
    np.minimum.at(low, piece[used], height)
    np.maximum.at(high, piece[used], height)
    mine = piece[used]
    goal = used[height <= low[mine] + bottom_band * (high[mine] - low[mine])]
    graph.add_weighted_edges_from((int(g), _GOAL, 0.0) for g in goal)
    return HairMesh(
        pixels=pixels,
        points=points,
        triangles=triangles,
        piece=piece,
        goal=goal,
        graph=graph,
        vertex_grid=grid_ids,
        stride=stride,
        in_base_frame=t_base_cam is not None,
    )


def nearest_vertex(mesh: HairMesh, start: tuple[float, float], max_px: float) -> int:
    """The mesh vertex nearest to pixel `start`, within `max_px`; PlanError if there is none."""
    in_mesh = np.fromiter(mesh.graph.nodes, np.int64)
    in_mesh = in_mesh[in_mesh != _GOAL]
    d2 = np.sum((mesh.pixels[in_mesh] - np.asarray(start, float)) ** 2, axis=1)
    best = int(np.argmin(d2))
    if d2[best] > max_px * max_px:
        raise PlanError("no_depth_at_start", f"no hair with depth within {max_px:.0f} px of {start}")
    return int(in_mesh[best])


def plan_mesh_path(mesh: HairMesh, start: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """A* from the vertex nearest `start` to the bottom band of its piece: (pixels (N, 2), points (N, 3))."""
    source = nearest_vertex(mesh, start, max_px=2.0 * mesh.stride)
    goal_points = mesh.points[mesh.goal[mesh.piece[mesh.goal] == mesh.piece[source]]]
    cache: dict[int, float] = {_GOAL: 0.0}

    def to_bottom(u: int, _target: int) -> float:
        if u not in cache:
            cache[u] = float(np.sqrt(np.min(np.sum((goal_points - mesh.points[u]) ** 2, axis=1))))
        return cache[u]

    route = nx.astar_path(mesh.graph, source, _GOAL, heuristic=to_bottom, weight="weight")
    ids = np.array(route[:-1], np.int64)
    return mesh.pixels[ids], mesh.points[ids]
