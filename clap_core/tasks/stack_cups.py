"""stack_cups: three flared cups on the table; nest the other two in the cup of the named colour.

Long-horizon: one sub-task per cup moved. Each cup is grasped by its rim wall as in pick_up_cup, held
over the top of the stack with the axes lined up and let go just above its nesting height, so that it
drops in and the leaning walls centre it.
"""

from __future__ import annotations

import numpy as np

from ..sim.assets import load_urdf
from ..sim.assets.cup import CupGeometry, cup_urdf
from ..sim.transforms import matrix_from_quat, quat_from_yaw, top_down_quat
from ..sim.world import TABLE_HEIGHT
from .base import LanguagePlan, Task
from .colors import palette, rgba
from .pick_up_cup import FINGER_REACH, GRASP_DEPTH, rim_grasp
from .registry import register
from .scene import sample_positions
from .skills import pick, place

CUP = CupGeometry(radius=0.032, height=0.085, wall=0.004, flare=0.014)
FINGERTIP_BELOW_GRASP = 0.011  # the Panda's fingertips reach this far below the grasp link
FINGER_CLEARANCE = 0.008  # the outer fingertip stays this far above the rim it lets a cup drop into
AXIS_TOLERANCE = 0.012  # a nested cup's axis is this close to the one it sits in
UPRIGHT = np.cos(np.radians(15))  # the cosine of the largest tilt of a cup that stands or sits upright
ON_TABLE = 0.01  # the named cup's bottom within this of the table


@register
class StackCups(Task):
    name = "stack_cups"
    variations = {0: "red", 3: "green"}

    def instructions(self):
        c = self.param
        return [f"stack the other cups on top of the {c} cup", f"put the other two cups into the {c} cup",
                f"nest the remaining cups inside the {c} one", f"place both other cups in the {c} cup, one in the other"]

    def plan(self):
        c = self.param
        return LanguagePlan((
            ("move above the rim of another cup", "grasp that cup by its rim", "lift that cup",
             f"move that cup above the {c} cup", f"lower that cup into the {c} cup"),
            ("move above the rim of the last cup", "grasp the last cup by its rim", "lift the last cup",
             f"move the last cup above the {c} cup", f"lower the last cup into the stack on the {c} cup"),
        ))

    def build(self, env, rng):
        world = env.world
        others = rng.choice(palette({self.param}), size=2, replace=False)
        self.colours = {"cup": self.param, "cup_a": others[0], "cup_b": others[1]}
        spots = sample_positions(rng, [CUP.rim_radius + FINGER_REACH] * 3, margin=0.01)
        for (name, colour), pos in zip(self.colours.items(), spots):
            quat = quat_from_yaw(rng.uniform(-np.pi, np.pi))
            world.add(name, load_urdf(world, cup_urdf(rgba(colour), CUP), tuple(pos), tuple(quat)), f"{colour} cup")

    def success(self, env):
        """The named cup stands upright on the table and the other two sit upright inside it, let go."""
        world = env.world

        def upright(name):
            return matrix_from_quat(world.pose(name)[1])[2, 2] > UPRIGHT

        base, _ = world.pose("cup")
        bottom, rim = world.aabb("cup")[0][2], world.aabb("cup")[1][2]
        if not upright("cup") or bottom > TABLE_HEIGHT + ON_TABLE:
            return False
        for name in ("cup_a", "cup_b"):
            centre, _ = world.pose(name)
            inside = bottom + CUP.wall < world.aabb(name)[0][2] < rim
            if not (upright(name) and inside and np.linalg.norm(centre[:2] - base[:2]) < AXIS_TOLERANCE
                    and not world.in_contact(name, "robot")):
                return False
        return True

    def expert(self, env):
        world = env.world
        base, _ = world.pose("cup")
        top = "cup"
        for subtask, (name, steps) in enumerate(zip(("cup_a", "cup_b"), self.plan().subtasks)):
            grasp, closing = rim_grasp(env, name, [c for c in self.colours if c != name], CUP)
            quat = top_down_quat(closing)
            objects = {f"{self.colours[name]} cup": world.pose(name)[0], f"{self.param} cup": base}
            yield from pick(grasp, quat, steps[:3], objects, subtask=subtask)
            yield from place(self._release(env, name, top), quat, steps[3:], objects, subtask=subtask)
            top = name

    def _release(self, env, held: str, top: str) -> np.ndarray:
        """The grasp-link position that holds the `held` cup's axis over the `top` cup's, its rim raised above
        the other's by its nesting height, or more where the outer fingertip would otherwise reach the rim."""
        world = env.world
        grip, _ = env.robot.grasp_pose()
        held_centre, top_centre = world.pose(held)[0], world.pose(top)[0]
        held_rim, top_rim = world.aabb(held)[1][2], world.aabb(top)[1][2]
        rise = max(CUP.nest_rise, GRASP_DEPTH + FINGERTIP_BELOW_GRASP + FINGER_CLEARANCE)
        shift = np.array([*(top_centre[:2] - held_centre[:2]), top_rim + rise - held_rim])
        return grip + shift
