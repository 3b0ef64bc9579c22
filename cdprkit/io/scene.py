"""The robot drawn for Foxglove's 3D panel: cables as lines, the platform as its convex hull, and
the enclosure of the position as a translucent box."""

from __future__ import annotations

import itertools
import json

import numpy as np

from ..model.geometry import Geometry
from .jsontext import SLOT, Slots, float_texts, int_texts

CABLE_COLOR = {"r": 1.0, "g": 0.6, "b": 0.1, "a": 1.0}
PLATFORM_COLOR = {"r": 0.2, "g": 0.5, "b": 0.9, "a": 0.5}
EDGE_COLOR = {"r": 0.1, "g": 0.2, "b": 0.5, "a": 1.0}
ENCLOSURE_COLOR = {"r": 0.1, "g": 0.9, "b": 0.3, "a": 0.3}
PRIMITIVES = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")
IDENTITY_POSE = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def _hull_2d(points: np.ndarray) -> list[int]:
    """Indices of the convex hull of 2-D points, counter-clockwise (Andrew's monotone chain)."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))

    def cross(o, a, b):
        return (points[a][0] - points[o][0]) * (points[b][1] - points[o][1]) - (points[a][1] - points[o][1]) * (points[b][0] - points[o][0])

    scale = float(np.ptp(points, axis=0).max()) or 1.0
    eps = 1e-9 * scale * scale
    lower, upper = [], []
    for i in order:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], i) <= eps:
            lower.pop()
        lower.append(i)
    for i in reversed(order):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], i) <= eps:
            upper.pop()
        upper.append(i)
    return lower[:-1] + upper[:-1]


def platform_mesh(points) -> tuple[np.ndarray, list[tuple[int, int, int]], list[tuple[int, int]]]:
    """(distinct points, hull triangles, hull edges) of the platform points, in the platform frame.

    The hull's faces are found by brute force (fine for the few points of a platform), merged
    plane by plane, each face fan-triangulated; edges are the faces' outlines (no diagonals).
    A planar platform gives one polygon.
    """
    pts = np.unique(np.asarray(points, dtype=float), axis=0)
    n = len(pts)
    scale = float(np.ptp(pts, axis=0).max()) or 1.0
    eps = 1e-9 * scale
    planes: dict[tuple, np.ndarray] = {}
    for i, j, k in itertools.combinations(range(n), 3):
        normal = np.cross(pts[j] - pts[i], pts[k] - pts[i])
        norm = np.linalg.norm(normal)
        if norm <= eps * scale:
            continue
        normal /= norm
        side = (pts - pts[i]) @ normal
        if np.all(side <= eps):
            pass
        elif np.all(side >= -eps):
            normal = -normal
        else:
            continue
        if np.all(np.abs(side) <= eps):  # planar platform: one face, either orientation
            normal = normal if (normal[np.argmax(np.abs(normal))] > 0) else -normal
        key = tuple(np.round(np.append(normal, normal @ pts[i]) / eps).astype(np.int64) // 1000)
        planes.setdefault(key, normal)
    triangles, edges = [], set()
    for normal in planes.values():
        offset = max(pts @ normal)
        members = [i for i in range(n) if abs(pts[i] @ normal - offset) <= eps]
        u = np.cross(normal, [1.0, 0.0, 0.0])
        if np.linalg.norm(u) < 0.5:
            u = np.cross(normal, [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(normal, u)
        local = np.array([[pts[i] @ u, pts[i] @ v] for i in members])
        ring = [members[i] for i in _hull_2d(local)]
        if len(ring) < 3:
            continue
        for a, b in zip(ring[1:-1], ring[2:]):
            triangles.append((ring[0], a, b))
        for a, b in zip(ring, ring[1:] + ring[:1]):
            edges.add((min(a, b), max(a, b)))
    return pts, triangles, sorted(edges)


def _point(p) -> dict:
    return {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])}


def _entity(frame: str, id: str, frame_locked: bool, metadata: list, **primitives) -> dict:
    """A SceneEntity with every primitive array Foxglove's schema requires (empty unless given)."""
    entity = {"timestamp": "@STAMP@", "frame_id": frame, "id": id, "lifetime": {"sec": 0, "nsec": 0},
              "frame_locked": frame_locked, "metadata": metadata}  # fmt: skip
    entity.update({name: primitives.get(name, []) for name in PRIMITIVES})
    return entity


class SceneRenderer:
    """SceneUpdate JSON for one pose, fast: the constant parts are rendered once."""

    def __init__(self, geometry: Geometry, platform_frame: str, cable_thickness: float = 0.01):
        frame = geometry.frame
        self.m = geometry.num_cables
        self.platform_points = np.array(geometry.platform_points)
        pts, triangles, edges = platform_mesh(geometry.platform_points)
        lines = {"type": 2, "pose": IDENTITY_POSE, "scale_invariant": False, "colors": [], "indices": []}
        platform = _entity(platform_frame, "platform", True, [], lines=[{
            **lines, "thickness": 0.005, "points": [_point(p) for e in edges for p in (pts[e[0]], pts[e[1]])], "color": EDGE_COLOR,
        }], triangles=[{
            "pose": IDENTITY_POSE, "points": [_point(pts[i]) for t in triangles for i in t], "color": PLATFORM_COLOR,
            "colors": [], "indices": [],
        }])  # fmt: skip
        cables = _entity(frame, "cables", False, [{"key": "cables", "value": ",".join(geometry.cable_names)}], lines=[{
            **lines, "thickness": cable_thickness, "points": "@POINTS@", "color": CABLE_COLOR,
        }])  # fmt: skip
        enclosure = _entity(frame, "enclosure", False, [], cubes="@CUBES@")
        text = json.dumps({"deletions": [], "entities": [cables, platform, enclosure]}, separators=(",", ":"))
        text = text.replace('"@STAMP@"', '{"sec":%s,"nsec":%s}' % (SLOT, SLOT))
        # The cable points alternate a fixed anchor (rendered now) and a moving platform point.
        anchor_points = [json.dumps(_point(a), separators=(",", ":")) for a in geometry.anchors]
        moving = '{"x":%s,"y":%s,"z":%s}' % (SLOT, SLOT, SLOT)  # filled with repr() of each float, as json.dumps writes them
        points = "[" + ",".join(a + "," + moving for a in anchor_points) + "]"
        text = text.replace('"@POINTS@"', points).replace('"@CUBES@"', "[" + SLOT + "]")
        self._template = Slots(text)  # slots: sec, nsec, points, sec, nsec (platform), sec, nsec, cube (enclosure)
        # The enclosure: a box at the centre of [min, max], axis-aligned in the world frame.
        xyz = '{"x":%s,"y":%s,"z":%s}' % (SLOT, SLOT, SLOT)
        orientation = json.dumps(IDENTITY_POSE["orientation"], separators=(",", ":"))
        self._cube = Slots('{"pose":{"position":' + xyz + ',"orientation":' + orientation + '},"size":' + xyz
                           + ',"color":' + json.dumps(ENCLOSURE_COLOR, separators=(",", ":")) + "}")  # fmt: skip

    def render_many(self, secs, nsecs, positions, rotations, boxes=None) -> list[bytes]:
        """One SceneUpdate per pose: secs, nsecs (N,), positions (N, 3), rotations (N, 3, 3);
        boxes (N, 3, 2) the position enclosures (min, max), drawn where finite."""
        world = (np.asarray(rotations, dtype=float) @ self.platform_points.T).transpose(0, 2, 1) + np.asarray(positions)[:, None, :]
        n, k = len(world), 3 * self.m
        if not n:
            return []
        # Slots: sec, nsec, the k moving point coordinates, sec, nsec. The numbers are the bulk of
        # the cost: all of the batch's in one float_texts call.
        table = self._template.table(n)
        table[:, 1] = table[:, 2 * k + 5] = table[:, 2 * k + 9] = int_texts(secs)
        table[:, 3] = table[:, 2 * k + 7] = table[:, 2 * k + 11] = int_texts(nsecs)
        table[:, 5 : 2 * k + 5 : 2] = np.array(float_texts(world), dtype=object).reshape(n, k)
        table[:, 2 * k + 13] = self._cubes(n, boxes)
        return Slots.join(table)

    def _cubes(self, n: int, boxes) -> list[bytes]:
        cubes = [b""] * n
        if boxes is None:
            return cubes
        boxes = np.asarray(boxes, dtype=float)
        drawn = np.flatnonzero(np.isfinite(boxes).all(axis=(1, 2)))
        if len(drawn):
            lo, hi = boxes[drawn, :, 0], boxes[drawn, :, 1]
            table = self._cube.table(len(drawn))
            table[:, 1::2] = np.array(float_texts(np.hstack([(lo + hi) / 2, hi - lo])), dtype=object).reshape(len(drawn), 6)
            for i, text in zip(drawn.tolist(), Slots.join(table)):
                cubes[i] = text
        return cubes
