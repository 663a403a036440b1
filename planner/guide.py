"""The way to the goal over the terrain's footholds: the contact search's cost-to-go and heading.

Before a search, :class:`Guide` samples footholds on every surface a foot may stand on (patches
on a grid, standable bars along their top), links two when one foot could step from one to the
other (within ``step`` horizontally and ``rise`` vertically, the body's way between them clear of
the obstacles), and runs Dijkstra from the goal region (after Tonneau et al.'s root guide: the
way first, then the contacts along it). It answers, for a point:

* :meth:`Guide.distance`: the length of the shortest foothold way to the goal [m] -- the
  search's heuristic, the stance's distance to the goal over the largest stride;
* :meth:`Guide.heading`: the direction the way leaves in (where a walking foot turns to).

A goal no foothold way reaches is refused before the search (:meth:`Guide.why_unreachable`
names the surface the way gets nearest the goal from).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from natmo.world.surfaces import Bar, Patch, polygon_margin

__all__ = ["Guide"]


class Guide:
    """Footholds of a terrain, linked by steps, with their way's length to the goal.

    Args:
        terrain: The terrain.
        start: Points the robot starts from (its soles) [m].
        spacing: Distance between sampled footholds [m].
        step: Longest step between two footholds, horizontally [m].
        rise: Largest height between two footholds [m].
        body_radius: The body's half width: a step's way keeps this far from the obstacles [m].
        min_bar: A standable bar shorter than this holds no sole (the sole's width) [m].
    """

    def __init__(self, terrain, start, *, spacing=0.1, step=0.45, rise=0.42, body_radius=0.25, min_bar=0.14):
        self.terrain = terrain
        pts, names = [], []
        start = np.atleast_2d(np.asarray(start, float))
        self._start = start.mean(axis=0)
        goal = np.asarray(terrain.goal.position, float)
        box_pts = [start[:, :2], goal[None, :2]]
        box_pts += [s.footprint() for s in terrain.patches if not s.infinite]
        box_pts += [np.array([b.a[:2], b.b[:2]]) for b in terrain.bars]
        lo = np.min(np.vstack(box_pts), axis=0) - 1.5
        hi = np.max(np.vstack(box_pts), axis=0) + 1.5
        for s in terrain.surfaces:
            if isinstance(s, Patch):
                fp = s.footprint() if not s.infinite else np.array([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]])
                a, b = fp.min(axis=0), fp.max(axis=0)
                gx = np.arange(a[0] + 0.5 * spacing, b[0], spacing)
                gy = np.arange(a[1] + 0.5 * spacing, b[1], spacing)
                grid = np.array([(x, y) for x in gx for y in gy]) if len(gx) and len(gy) else np.zeros((0, 2))
                if not s.infinite and len(grid) < 4:  # a small stone: its centre at least
                    grid = np.vstack([grid, s.center[None, :2]])
                margin = min(0.03, 0.25 * float(np.min(b - a)))
                for p in grid:
                    if s.infinite or polygon_margin(fp, p) >= margin:
                        pts.append(s.point_at(p))
                        names.append(s.name)
            elif isinstance(s, Bar) and s.standable and s.length >= min_bar:
                n = max(2, int(s.length / spacing))
                for u in np.linspace(0.15, 0.85, n):
                    pts.append(s.a + u * (s.b - s.a) + [0.0, 0.0, s.radius])
                    names.append(s.name)
        pts = np.array(pts) if pts else np.zeros((0, 3))
        keep = np.array([self._free(p, n) for p, n in zip(pts, names, strict=True)], dtype=bool)
        self.points, self.surfaces = pts[keep], [n for n, k in zip(names, keep, strict=True) if k]
        self.tree = cKDTree(self.points[:, :2]) if len(self.points) else None
        pairs = self.tree.query_pairs(step, output_type="ndarray") if self.tree is not None else np.zeros((0, 2), int)
        if len(pairs):
            dz = np.abs(self.points[pairs[:, 0], 2] - self.points[pairs[:, 1], 2])
            pairs = pairs[dz <= rise]
            pairs = pairs[self._clear(self.points[pairs[:, 0]], self.points[pairs[:, 1]], body_radius)]
        w = np.linalg.norm(self.points[pairs[:, 0]] - self.points[pairs[:, 1]], axis=1) if len(pairs) else []
        n = len(self.points)
        graph = coo_matrix((w, (pairs[:, 0], pairs[:, 1])), shape=(n, n)) if len(pairs) else coo_matrix((n, n))
        self.graph, self.step, self.rise = graph.tocsr(), float(step), float(rise)
        self.graph = (self.graph + self.graph.T).tocsr()
        self.goal_nodes = self._goal_nodes()
        if len(self.goal_nodes) and n:
            self.dist = dijkstra(graph, directed=False, indices=self.goal_nodes, min_only=True)
        else:
            self.dist = np.full(n, np.inf)
        self.edges = pairs

    def _free(self, p: np.ndarray, surface: str) -> bool:
        """A foothold is free where no other solid covers it and no obstacle stands on it."""
        t = self.terrain
        for s in t.patches:
            if s.name != surface and not s.infinite and s.height > p[2] + 0.01 and s.contains(p, -0.12):
                return False
        return not any(o.contains_xy(p, 0.12) and o.bottom < p[2] + 0.5 for o in t.obstacles)

    def _clear(self, a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
        """Per step from ``a[k]`` to ``b[k]``: whether the body's way keeps ``radius`` from every obstacle."""
        ok = np.ones(len(a), dtype=bool)
        for o in self.terrain.obstacles:
            high = o.top >= np.minimum(a[:, 2], b[:, 2]) + 0.05
            poly = o.footprint(radius)
            for u in np.linspace(0.0, 1.0, 5):
                p = a[:, :2] + u * (b[:, :2] - a[:, :2])
                inside = np.ones(len(a), dtype=bool)
                for e0, e1 in zip(poly, np.roll(poly, -1, axis=0), strict=True):
                    e = e1 - e0
                    inside &= e[0] * (p[:, 1] - e0[1]) - e[1] * (p[:, 0] - e0[0]) >= 0.0
                ok &= ~(inside & high)
        return ok

    def _goal_nodes(self) -> np.ndarray:
        g = self.terrain.goal
        if not len(self.points):
            return np.zeros(0, int)
        on = np.array([g.surface is None or s == g.surface for s in self.surfaces])
        d = np.linalg.norm(self.points[:, :2] - g.position[:2], axis=1)
        inside = np.flatnonzero(on & (d <= g.tolerance + 0.1))
        if len(inside):
            return inside
        cand = np.flatnonzero(on)
        return cand[np.argsort(d[cand])[:1]] if len(cand) else np.zeros(0, int)

    def _near(self, point, surface: str | None, radius: float = 0.3) -> np.ndarray:
        p = np.asarray(point, float)
        if self.tree is None:
            return np.zeros(0, int)
        idx = np.array(self.tree.query_ball_point(p[:2], radius), dtype=int)
        if surface is not None and len(idx):
            same = idx[[self.surfaces[i] == surface for i in idx]]
            idx = same if len(same) else idx
        if len(idx):
            idx = idx[np.abs(self.points[idx, 2] - p[2]) < 0.25] if surface is None else idx
        return idx

    def distance(self, point, surface: str | None = None) -> float:
        """Length of the shortest foothold way from ``point`` (on ``surface``) to the goal [m] (inf: none)."""
        p = np.asarray(point, float)
        idx = self._near(p, surface)
        if not len(idx):
            _, k = self.tree.query(p[:2])
            idx = np.array([k])
        return float(np.min(self.dist[idx] + np.linalg.norm(self.points[idx] - p, axis=1)))

    def way(self, start) -> list[tuple[float, str]]:
        """The footholds of the shortest way from ``start`` to the goal: (height [m], surface) each."""
        p = np.asarray(start, float)
        if self.tree is None:
            return []
        # from the start's nearest foothold, follow the distances down to the goal
        _, k = (
            self.tree.query(np.asarray(self._start, float)[:2]) if self._start is not None else self.tree.query(p[:2])
        )
        out, seen = [], set()
        while np.isfinite(self.dist[k]) and k not in seen:
            seen.add(k)
            out.append((float(self.points[k, 2]), self.surfaces[k]))
            if self.dist[k] <= 1e-9:
                break
            row = self.graph.getrow(int(k))
            if not len(row.indices):
                break
            k = int(row.indices[int(np.argmin(self.dist[row.indices] + row.data))])
        return out

    def next_foothold(self, point, surface: str | None = None) -> tuple[np.ndarray, str] | None:
        """The foothold one step on along the shortest way from ``point`` (on ``surface``): (point, surface)."""
        p = np.asarray(point, float)
        idx = self._near(p, surface, radius=0.15)
        if not len(idx):
            return None
        k = idx[int(np.argmin(self.dist[idx] + np.linalg.norm(self.points[idx] - p, axis=1)))]
        row = self.graph.getrow(int(k))
        nbrs = row.indices
        if not len(nbrs) or not np.isfinite(self.dist[k]):
            return None
        j = nbrs[int(np.argmin(self.dist[nbrs] + row.data))]
        return self.points[j].copy(), self.surfaces[j]

    def heading(self, point, surface: str | None = None, current: float | None = None) -> float:
        """The direction the shortest way leaves ``point`` in [rad] (world yaw); at the goal, its yaw
        (or ``current`` where the goal has none)."""
        p = np.asarray(point, float)
        g = self.terrain.goal
        if float(np.linalg.norm(p[:2] - g.position[:2])) <= g.tolerance + 0.05:
            return float(g.yaw) if g.yaw is not None else (current if current is not None else 0.0)
        idx = np.array(self.tree.query_ball_point(p[:2], 0.6), dtype=int) if self.tree is not None else []
        if not len(idx):
            return current if current is not None else 0.0
        cost = self.dist[idx] + np.linalg.norm(self.points[idx] - p, axis=1)
        k = idx[int(np.argmin(cost))]
        d = self.points[k, :2] - p[:2]
        if float(np.linalg.norm(d)) < 1e-6:
            return current if current is not None else 0.0
        return float(math.atan2(d[1], d[0]))

    def why_unreachable(self, start) -> str | None:
        """None when a foothold way links ``start`` to the goal, else why not (in words)."""
        g = self.terrain.goal
        if not len(self.goal_nodes):
            on = f" on {g.surface!r}" if g.surface else ""
            return f"no foothold{on} lies within {g.tolerance:g} m of the goal {np.round(g.position[:2], 3).tolist()}"
        start = np.atleast_2d(np.asarray(start, float))
        if all(math.isfinite(self.distance(p)) for p in start):
            return None
        _, k = self.tree.query(start[0, :2])
        comp = np.flatnonzero(np.isfinite(dijkstra(self.graph, directed=False, indices=int(k))))
        gap = np.linalg.norm(self.points[comp, :2] - g.position[:2], axis=1)
        near = comp[int(np.argmin(gap))]
        return (
            f"no foothold way links the start to the goal: steps of <= {self.step:g} m and rises of <= "
            f"{self.rise:g} m from the start reach {self.surfaces[near]!r} at best, "
            f"{float(np.min(gap)):.2f} m from the goal"
        )
