"""[sim]: the simulated person, shared by the sim camera (camera_kinect) and the sim arm (arm_jaco).

Both processes build the same World from these settings, so the arm feels the head the camera sees;
strokes the arm executes reach the camera's world over `sim/stroke`.
"""

from __future__ import annotations

from dataclasses import dataclass

from common.errors import ConfigError
from common.wire import spec
from sim_world.head import DEFAULT_CENTRE_M


@dataclass(kw_only=True)
class SimSettings:
    """[sim]: the simulated head and hair."""

    style: str = spec("medium-wavy", doc="LENGTH-CURL: short|medium|long - straight|wavy|curly")
    color: str = spec("brown", choices=("black", "brown", "auburn", "blond", "grey"))
    view: str = spec("left", choices=("left", "front", "right"), doc="where the camera looks from")
    seed: int = spec(0, lo=0, hi=2**31)
    motion: float = spec(1.0, lo=0, hi=5, doc="how much the person sways (0: still)")
    head_x_m: float = spec(DEFAULT_CENTRE_M[0], lo=-1.5, hi=1.5, doc="head centre in the robot base frame")
    head_y_m: float = spec(DEFAULT_CENTRE_M[1], lo=-1.5, hi=1.5)
    head_z_m: float = spec(DEFAULT_CENTRE_M[2], lo=-1.0, hi=2.0)
    camera_follows_head: bool = spec(True, doc="false: the Kinect stays where it films a person at the default "
                                     "position (a mounted camera) while head_x/y/z_m move the person")


def build_world(s: SimSettings):
    """The World these settings describe (imports the renderer only when a sim backend is used)."""
    from sim_world.head import HeadParams
    from sim_world.style import HairStyle
    from sim_world.world import World

    try:
        style = HairStyle.parse(s.style, color=s.color)
    except ValueError as exc:
        raise ConfigError(f"[sim] style/color: {exc}") from None
    around = None if s.camera_follows_head else HeadParams().pose()
    return World(style, seed=s.seed, head=HeadParams(centre_m=(s.head_x_m, s.head_y_m, s.head_z_m)), motion=s.motion,
                 cameras_around=around)
