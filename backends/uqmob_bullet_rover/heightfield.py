"""The scenario's ground as a static Bullet body, to be seen, never touched.

The wheels' contact with the ground is the wheel-soil model's (external forces, see
:mod:`uqmob_bullet_rover.traverse`): Bullet makes no contacts. The ground body is there so that a
viewer of the world (PyBullet's GUI, a shared-memory client, ``saveBullet``) shows the rover on the
terrain it drives on: a :class:`~uqmob_terrain.HeightmapTerrain` becomes a ``GEOM_HEIGHTFIELD``
with the map's own grid, a :class:`~uqmob_terrain.PlaneTerrain` a ``GEOM_PLANE`` with the plane's
normal. Its collision group and mask are 0, like the rover's links, so it changes no result (tested
bit for bit against a world without it).

Bullet's heightfield: ``numHeightfieldRows`` points along its local x, ``numHeightfieldColumns``
along y, the heights of row ``i``, column ``j`` at ``data[i + j * rows]``, the grid spacing in
``meshScale``; the shape's origin is the centre of its bounding box, half-way between the lowest
and highest heights. :func:`heightfield_placement` gives the world position that puts every grid
point at its map coordinates (tested by ray casts against the map's heights).
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from uqmob_terrain.heightmap import HeightmapTerrain
from uqmob_terrain.plane import PlaneTerrain
from uqmob_terrain.protocol import Terrain


def heightfield_placement(terrain: HeightmapTerrain) -> tuple[list[float], list[float]]:
    """``meshScale`` and the world position of Bullet's heightfield for ``terrain``'s grid.

    Examples
    --------
    >>> xs, ys = np.linspace(0.0, 10.0, 41), np.linspace(-5.0, 5.0, 21)
    >>> terrain = HeightmapTerrain(xs, ys, 0.1 * ys[None, :] + 0.0 * xs[:, None])
    >>> heightfield_placement(terrain)
    ([0.25, 0.5, 1.0], [5.0, 0.0, 0.0])
    """
    x0, x1, y0, y1 = terrain.bounds
    scale = [(x1 - x0) / (len(terrain.x) - 1), (y1 - y0) / (len(terrain.y) - 1), 1.0]
    z = terrain.elevation
    position = [0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (float(z.min()) + float(z.max()))]
    return scale, position


def load_ground(p: ModuleType, client: int, terrain: Terrain, collide: bool = False) -> int | None:
    """Add ``terrain`` to ``client``'s world as a static body; its id (None for other terrains).

    ``collide`` keeps Bullet's collision filter on (for the ray-cast test of the placement only):
    a rover's world never has it.
    """
    if isinstance(terrain, HeightmapTerrain):
        scale, position = heightfield_placement(terrain)
        rows, columns = len(terrain.x), len(terrain.y)
        shape = p.createCollisionShape(
            p.GEOM_HEIGHTFIELD,
            meshScale=scale,
            heightfieldData=np.asarray(terrain.elevation, dtype=np.float64).ravel(order="F").tolist(),
            numHeightfieldRows=rows,
            numHeightfieldColumns=columns,
            physicsClientId=client,
        )
    elif isinstance(terrain, PlaneTerrain):
        position = [0.0, 0.0, 0.0]
        shape = p.createCollisionShape(
            p.GEOM_PLANE, planeNormal=terrain.unit_normal.tolist(), physicsClientId=client
        )
    else:
        return None
    body = int(
        p.createMultiBody(
            baseMass=0.0, baseCollisionShapeIndex=shape, basePosition=position, physicsClientId=client
        )
    )
    if not collide:
        p.setCollisionFilterGroupMask(body, -1, 0, 0, physicsClientId=client)
    return body
