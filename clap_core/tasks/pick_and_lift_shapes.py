"""pick_and_lift_cylinder / _star / _moon / _toy (L2): pick_and_lift with a red object of a shape the
training scenes never show (the toy is GemBench's red rubber duck), among distractor blocks of
pick_and_lift's training colours. Success as pick_and_lift's: held, and at the target."""

from __future__ import annotations

from abc import abstractmethod
from typing import ClassVar

import numpy as np

from ..sim.assets import load_urdf
from ..sim.assets.objects import block_urdf, marker_urdf
from ..sim.assets.shapes import GraspableObject, cylinder_object, moon_object, star_object, duck_object
from ..sim.transforms import matrix_from_quat, quat_from_yaw, top_down_quat, yaw_of
from ..sim.world import TABLE_HEIGHT
from .base import LanguagePlan, Task
from .colors import palette, rgba
from .pick_and_lift import BLOCK, UNSEEN, lifted_to
from .registry import register
from .scene import sample_positions
from .skills import keyframe, pick

DISTRACTORS = 2
FOOTPRINT = 0.05  # radius kept free around each object: the largest shape and the open fingers


class PickAndLiftShape(Task):
    """Grasp the red object and lift it to the target sphere. Subclasses name the shape and make it."""

    shape: ClassVar[str]  # what the instructions call the object
    variations = {0: "red"}

    @abstractmethod
    def make_object(self) -> GraspableObject:
        """The red object, generated."""

    def instructions(self):
        thing = f"{self.param} {self.shape}"
        return [f"pick up the {thing} and lift it up to the target", f"grasp the {thing} to the target",
                f"lift the {thing} up to the target", f"take the {thing} and raise it to the sphere"]

    def plan(self):
        thing = f"{self.param} {self.shape}"
        return LanguagePlan(((f"move above the {thing}", f"grasp the {thing}", f"lift the {thing}",
                              f"move the {thing} to the target"),))

    def build(self, env, rng):
        world = env.world
        self.object = self.make_object()
        spots = sample_positions(rng, [FOOTPRINT] * (1 + DISTRACTORS))
        quat = quat_from_yaw(rng.uniform(-np.pi, np.pi))
        world.add("object", load_urdf(world, self.object.urdf, tuple(spots[0] + [0, 0, self.object.rest_height]),
                                      tuple(quat)), f"{self.param} {self.shape}")
        # distractors of pick_and_lift's training colours, so that only the shape is new
        colours = rng.choice(palette({self.param, *UNSEEN}), size=DISTRACTORS, replace=False)
        for i, (colour, spot) in enumerate(zip(colours, spots[1:])):
            body = load_urdf(world, block_urdf((BLOCK,) * 3, rgba(colour)), tuple(spot + [0, 0, BLOCK / 2]),
                             tuple(quat_from_yaw(rng.uniform(-np.pi, np.pi))))
            world.add(f"distractor{i}", body, f"{colour} block")
        xy = sample_positions(rng, [0.05])[0][:2]
        self.target = np.array([*xy, TABLE_HEIGHT + rng.uniform(0.20, 0.30)])
        world.add("target", load_urdf(world, marker_urdf(0.03, (0.9, 0.9, 0.9, 0.5)), tuple(self.target), fixed=True))

    def success(self, env):
        return lifted_to(env, "object", self.target)

    def expert(self, env):
        world, thing = env.world, f"{self.param} {self.shape}"
        pos, quat = world.pose("object")
        grasp = pos + matrix_from_quat(quat) @ np.asarray(self.object.grasp_point)
        grip = top_down_quat(yaw_of(quat) + self.object.closing_angle)
        objects = {thing: pos, "target": self.target}
        reach, take, lift, move = self.plan().steps
        yield from pick(grasp, grip, (reach, take, lift), objects)
        # bring the object's centre, not the hand, to the target: the grasp point is off-centre on some
        # shapes and the fingers shift the object a little as they close
        hand, hand_quat = env.robot.grasp_pose()
        held, _ = world.pose("object")
        yield keyframe(self.target + hand - held, hand_quat, False, move, {thing: held, "target": self.target})


@register
class PickAndLiftCylinder(PickAndLiftShape):
    name = "pick_and_lift_cylinder"
    shape = "cylinder"

    def make_object(self):
        return cylinder_object(rgba(self.param))


@register
class PickAndLiftStar(PickAndLiftShape):
    name = "pick_and_lift_star"
    shape = "star"

    def make_object(self):
        return star_object(rgba(self.param))


@register
class PickAndLiftMoon(PickAndLiftShape):
    name = "pick_and_lift_moon"
    shape = "moon"

    def make_object(self):
        return moon_object(rgba(self.param))


@register
class PickAndLiftToy(PickAndLiftShape):
    name = "pick_and_lift_toy"
    shape = "rubber duck"

    def make_object(self):
        return duck_object(rgba(self.param))
