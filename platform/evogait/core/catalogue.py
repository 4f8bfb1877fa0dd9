"""The module catalogue: the physical values of every module kind, in one place (SPEC §1).

SI units throughout (metres, kilograms, radians, newton-metres). These are the measured
RoboGen-style modules used with MuJoCo by the paper's group; the MJCF builder reads them from
here and nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final


@dataclass(frozen=True, slots=True)
class BoxModule:
    """A rigid box module: full edge lengths (x along its facing, y across, z up), mass."""

    size: tuple[float, float, float]
    mass: float


@dataclass(frozen=True, slots=True)
class HingeModule:
    """An active hinge: a frame on the parent side, a servo and plate on the child side.

    Offsets are measured along the limb from the hinge's attachment face (its back end).
    """

    frame_size: tuple[float, float, float]
    frame_offset: float
    frame_mass: float
    servo_size: tuple[float, float, float]
    servo_offset: float
    joint_offset: float
    servo_mass: float
    plate_size: tuple[float, float, float]
    plate_mass: float
    joint_range: float
    effort: float
    velocity: float
    armature: float
    friction: float
    kp: float
    kv: float


CORE: Final = BoxModule(size=(0.089, 0.089, 0.0603), mass=0.250)
BRICK: Final = BoxModule(size=(0.06288625, 0.06288625, 0.0603), mass=0.030)
HINGE: Final = HingeModule(
    frame_size=(0.018, 0.053, 0.0165891),
    frame_offset=0.04525,
    frame_mass=0.011,
    servo_size=(0.0583, 0.0512, 0.020),
    servo_offset=0.0299,
    joint_offset=0.0119,
    servo_mass=0.058,
    plate_size=(0.002, 0.053, 0.053),
    plate_mass=0.020,
    joint_range=1.047197551,
    effort=0.948013269,
    velocity=6.338968228,
    armature=0.002,
    friction=1.0,
    kp=5.0,
    kv=0.05,
)
