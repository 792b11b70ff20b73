"""ROS 2 (Jazzy) messages built from sa-rules values, through the rosbags typestore.

rosbags' message classes have no defaults, so every field is given here, once; the bag writer,
the live view and the replay's decoder share these builders. Headings travel as quaternions
whose decoded yaw (:func:`yaw_of`) is the simulated heading bit for bit, so a replayed bag
feeds the engine exactly the poses the simulator saw.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import TYPE_CHECKING, Any

from sa_rules.errors import SaRulesError
from sa_rules.geometry import Rect, wrap_angle

if TYPE_CHECKING:
    from sa_rules.site_map import OccupancyMap

ROS_EXTRA = "needs the ros extra: pip install 'sa-rules[ros]'"

ODOMETRY = "nav_msgs/msg/Odometry"
TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
TF = "tf2_msgs/msg/TFMessage"
MARKERS = "visualization_msgs/msg/MarkerArray"
STRING = "std_msgs/msg/String"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
CMD_TYPES = {"twist": TWIST, "stamped": TWIST_STAMPED}


@lru_cache(maxsize=1)
def typestore() -> Any:
    """The Jazzy typestore (built once: it takes about 0.1 s)."""
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise SaRulesError(ROS_EXTRA) from None
    return get_typestore(Stores.ROS2_JAZZY)


def yaw_of(z: float, w: float) -> float:
    """The heading of a planar quaternion (x = y = 0)."""
    return wrap_angle(2.0 * math.atan2(z, w))


def quaternion_z_w(theta: float) -> tuple[float, float]:
    """(z, w) of the rotation by ``theta`` about z, nudged by a few ulps of z where needed so
    that :func:`yaw_of` gives back ``theta`` exactly (it does not for about 8 % of angles)."""
    z, w = math.sin(theta / 2.0), math.cos(theta / 2.0)
    if w < 0.0:
        z, w = -z, -w
    for direction in (math.inf, -math.inf):
        zz = z
        for _ in range(4):
            if yaw_of(zz, w) == theta:
                return zz, w
            zz = math.nextafter(zz, direction)
    return z, w


class Builder:
    """Message constructors over one typestore."""

    def __init__(self) -> None:
        self.ts = ts = typestore()
        t = ts.types
        self.Time, self.Header = t["builtin_interfaces/msg/Time"], t["std_msgs/msg/Header"]
        self.Duration = t["builtin_interfaces/msg/Duration"]
        self.Vector3, self.Point = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Point"]
        self.Quaternion, self.Pose = t["geometry_msgs/msg/Quaternion"], t["geometry_msgs/msg/Pose"]
        self.Twist, self.TwistStamped = t[TWIST], t[TWIST_STAMPED]
        self.Color = t["std_msgs/msg/ColorRGBA"]
        self._t = t
        import numpy as np

        self._np = np
        self._cov = np.zeros(36)

    def header(self, stamp_ns: int, frame: str) -> Any:
        return self.Header(
            stamp=self.Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=frame
        )

    def pose(self, x: float, y: float, theta: float, z_m: float = 0.0) -> Any:
        qz, qw = quaternion_z_w(theta)
        return self.Pose(
            position=self.Point(x=x, y=y, z=z_m),
            orientation=self.Quaternion(x=0.0, y=0.0, z=qz, w=qw),
        )

    def twist(self, v: float, omega: float) -> Any:
        return self.Twist(
            linear=self.Vector3(x=v, y=0.0, z=0.0), angular=self.Vector3(x=0.0, y=0.0, z=omega)
        )

    def command(self, msgtype: str, stamp_ns: int, frame: str, v: float, omega: float) -> Any:
        tw = self.twist(v, omega)
        if msgtype == TWIST:
            return tw
        return self.TwistStamped(header=self.header(stamp_ns, frame), twist=tw)

    def odometry(self, stamp_ns: int, rid: str, pose: tuple, velocity: tuple) -> Any:
        t = self._t
        return t[ODOMETRY](
            header=self.header(stamp_ns, "map"),
            child_frame_id=f"{rid}/base_link",
            pose=t["geometry_msgs/msg/PoseWithCovariance"](
                pose=self.pose(*pose), covariance=self._cov
            ),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](
                twist=self.twist(*velocity), covariance=self._cov
            ),
        )

    def tf(self, stamp_ns: int, poses: dict[str, tuple]) -> Any:
        t = self._t
        out = []
        for rid, (x, y, theta) in poses.items():
            qz, qw = quaternion_z_w(theta)
            out.append(
                t["geometry_msgs/msg/TransformStamped"](
                    header=self.header(stamp_ns, "map"),
                    child_frame_id=f"{rid}/base_link",
                    transform=t["geometry_msgs/msg/Transform"](
                        translation=self.Vector3(x=x, y=y, z=0.0),
                        rotation=self.Quaternion(x=0.0, y=0.0, z=qz, w=qw),
                    ),
                )
            )
        return t[TF](transforms=out)

    def string(self, text: str) -> Any:
        return self._t[STRING](data=text)

    def marker(
        self,
        stamp_ns: int,
        ns: str,
        mid: int,
        kind: str,
        *,
        pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        z_m: float = 0.0,
        scale: tuple = (1.0, 1.0, 1.0),
        rgba: tuple = (1.0, 1.0, 1.0, 1.0),
        points: Sequence[tuple[float, float]] = (),
        text: str = "",
        lifetime_ns: int = 0,
    ) -> Any:
        t, np = self._t, self._np
        m = t["visualization_msgs/msg/Marker"]
        return m(
            header=self.header(stamp_ns, "map"),
            ns=ns,
            id=mid,
            type=getattr(m, kind),
            action=m.ADD,
            pose=self.pose(*pose, z_m=z_m),
            scale=self.Vector3(x=scale[0], y=scale[1], z=scale[2]),
            color=self.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]),
            lifetime=self.Duration(sec=lifetime_ns // 10**9, nanosec=lifetime_ns % 10**9),
            frame_locked=False,
            points=[self.Point(x=x, y=y, z=z_m) for x, y in points],
            colors=[],
            texture_resource="",
            texture=t["sensor_msgs/msg/CompressedImage"](
                header=self.header(0, ""), format="", data=np.zeros(0, np.uint8)
            ),
            uv_coordinates=[],
            text=text,
            mesh_resource="",
            mesh_file=t["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
            mesh_use_embedded_materials=False,
        )

    def box(self, stamp_ns: int, ns: str, mid: int, r: Rect, rgba: tuple, height_m: float) -> Any:
        return self.marker(
            stamp_ns,
            ns,
            mid,
            "CUBE",
            pose=((r.xmin + r.xmax) / 2, (r.ymin + r.ymax) / 2, 0.0),
            z_m=height_m / 2,
            scale=(r.xmax - r.xmin, r.ymax - r.ymin, height_m),
            rgba=rgba,
        )

    def occupancy_grid(self, stamp_ns: int, occupancy: OccupancyMap) -> Any:
        """The map as map_server publishes it: frame ``map``, the origin the map's lower-left
        corner (yaw 0), ``data`` the cell values row-major from the bottom row."""
        t = self._t
        x0, y0 = occupancy.origin_m
        return t[OCCUPANCY_GRID](
            header=self.header(stamp_ns, "map"),
            info=t["nav_msgs/msg/MapMetaData"](
                map_load_time=self.header(stamp_ns, "").stamp,
                resolution=occupancy.resolution_m,
                width=occupancy.width,
                height=occupancy.height,
                origin=self.pose(x0, y0, 0.0),
            ),
            data=self._np.ascontiguousarray(occupancy.occupancy, dtype=self._np.int8).ravel(),
        )

    def markers(self, markers: list[Any]) -> Any:
        return self._t[MARKERS](markers=markers)

    def serialize(self, msg: Any) -> bytes:
        return self.ts.serialize_cdr(msg, msg.__msgtype__)
