"""The cart and its two pendulums as a Foxglove 3D scene (``foxglove.SceneUpdate``), from a
state q = [q1, q2, q3] and the nominal pose q^N drawn as a faint ghost. No rclpy.

World frame ``world``: x along the rail, z up, the pendulums swing in the x-z plane. The
geometry is the plant's own (:func:`pkg_plant.model.positions`), so the scene shows the state
the plant integrates: both links hang from the cart's pivot, at their real lengths.
"""

from __future__ import annotations

from dataclasses import dataclass

from foxglove.messages import (
    Color,
    CubePrimitive,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)
from pkg_plant.model import positions
from pkg_plant.params import PlantParams

FRAME = "world"
IDENTITY = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
CART_SIZE = (0.8, 0.5, 0.3)  # [m] drawn, not the plant's (it has none)
RAIL_HALF_LENGTH = 6.0  # [m]
BOB_DIAMETER = (0.35, 0.30)  # [m] drawn
SOLID, GHOST = 1.0, 0.25  # alpha of the state and of the nominal pose


@dataclass(frozen=True)
class Palette:
    cart: tuple = (0.25, 0.45, 0.85)
    link_1: tuple = (0.85, 0.35, 0.2)
    link_2: tuple = (0.2, 0.65, 0.35)
    rail: tuple = (0.5, 0.5, 0.5)


def _color(rgb, alpha: float) -> Color:
    return Color(r=rgb[0], g=rgb[1], b=rgb[2], a=alpha)


def _point(x: float, z: float) -> Point3:
    return Point3(x=x, y=0.0, z=z)


def _pose(x: float, z: float) -> Pose:
    return Pose(position=Vector3(x=x, y=0.0, z=z), orientation=IDENTITY)


def pendulum(entity_id: str, q, params: PlantParams, stamp: Timestamp, alpha: float,
             palette: Palette = Palette()) -> SceneEntity:
    """The cart, both links and bobs at q, as one entity."""
    pivot, bob_1, bob_2 = positions(q, params)
    cart = CubePrimitive(pose=_pose(pivot[0], 0.0),
                         size=Vector3(x=CART_SIZE[0], y=CART_SIZE[1], z=CART_SIZE[2]),
                         color=_color(palette.cart, alpha))
    links = [LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=_pose(0.0, 0.0),
                           thickness=0.06, scale_invariant=False,
                           points=[_point(*pivot), _point(*bob)],
                           color=_color(rgb, alpha))
             for bob, rgb in ((bob_1, palette.link_1), (bob_2, palette.link_2))]
    bobs = [SpherePrimitive(pose=_pose(*bob), size=Vector3(x=d, y=d, z=d),
                            color=_color(rgb, alpha))
            for bob, d, rgb in ((bob_1, BOB_DIAMETER[0], palette.link_1),
                                (bob_2, BOB_DIAMETER[1], palette.link_2))]
    return SceneEntity(timestamp=stamp, frame_id=FRAME, id=entity_id, cubes=[cart],
                       lines=links, spheres=bobs)


def rail(stamp: Timestamp, palette: Palette = Palette()) -> SceneEntity:
    line = LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=_pose(0.0, 0.0),
                         thickness=0.03, scale_invariant=False,
                         points=[_point(-RAIL_HALF_LENGTH, -CART_SIZE[2] / 2),
                                 _point(RAIL_HALF_LENGTH, -CART_SIZE[2] / 2)],
                         color=_color(palette.rail, SOLID))
    return SceneEntity(timestamp=stamp, frame_id=FRAME, id="rail", lines=[line])


def scene(stamp_ns: int, q, q_nominal, params: PlantParams) -> SceneUpdate:
    """The rail, the pendulum at q and, where known, its ghost at q^N."""
    stamp = Timestamp(sec=stamp_ns // 1_000_000_000, nsec=stamp_ns % 1_000_000_000)
    entities = [rail(stamp), pendulum("pendulum", q, params, stamp, SOLID)]
    if q_nominal is not None:
        entities.append(pendulum("nominal", q_nominal, params, stamp, GHOST))
    return SceneUpdate(entities=entities)
