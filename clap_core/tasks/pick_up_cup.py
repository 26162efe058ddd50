"""pick_up_cup: grasp the cup of the named colour by its rim and lift it; the other cups stay put."""

from __future__ import annotations

import numpy as np

from ..sim.assets import load_urdf
from ..sim.assets.cup import CupGeometry, cup_urdf
from ..sim.transforms import quat_from_yaw, top_down_quat, yaw_of
from ..sim.world import TABLE_HEIGHT
from .base import LanguagePlan, Task
from .colors import palette, rgba
from .registry import register
from .scene import sample_positions
from .skills import pick

CUP = CupGeometry()
UNSEEN = ("gray", "olive", "purple")  # L2 colours of this task: never distractors
FINGER_REACH = 0.035  # how far the open outer finger stands beyond the wall
GRASP_DEPTH = 0.02  # grasp link below the rim: the fingertips hold the top of the wall
LIFTED = 0.10  # the cup's bottom must be this far above the table
ON_TABLE = 0.01  # a distractor's bottom higher than this was lifted or knocked over


@register
class PickUpCup(Task):
    name = "pick_up_cup"
    variations = {8: "magenta", 9: "silver", 10: "gray", 11: "orange", 12: "olive", 13: "purple"}

    def instructions(self):
        c = self.param
        return [f"pick up the {c} cup", f"lift the {c} cup off the table", f"grasp the {c} cup and raise it",
                f"take the {c} cup and pick it up"]

    def plan(self):
        c = self.param
        return LanguagePlan(((f"move above the rim of the {c} cup", f"grasp the {c} cup", f"lift the {c} cup"),))

    def build(self, env, rng):
        n_distractors = int(rng.integers(1, 3))
        distractors = rng.choice(palette({self.param, *UNSEEN}), size=n_distractors, replace=False)
        # room around each cup for the open outer finger
        spots = sample_positions(rng, [CUP.radius + FINGER_REACH] * (1 + n_distractors), margin=0.01)
        self.cups = ["cup"] + [f"distractor{i}" for i in range(n_distractors)]
        for name, colour, pos in zip(self.cups, (self.param, *distractors), spots):
            quat = quat_from_yaw(rng.uniform(-np.pi, np.pi))
            env.world.add(name, load_urdf(env.world, cup_urdf(rgba(colour), CUP), tuple(pos), tuple(quat)),
                          f"{colour} cup")

    def success(self, env):
        heights = {name: env.world.aabb(name)[0][2] - TABLE_HEIGHT for name in self.cups}
        others_down = all(h < ON_TABLE for name, h in heights.items() if name != "cup")
        return heights["cup"] > LIFTED and others_down

    def expert(self, env):
        grasp, closing = rim_grasp(env, "cup", self.cups[1:], CUP)
        objects = {f"{self.param} cup": env.world.pose("cup")[0]}
        yield from pick(grasp, top_down_quat(closing), self.plan().steps, objects)


def rim_grasp(env, cup: str, others: list[str], geometry: CupGeometry) -> tuple[np.ndarray, float]:
    """Where to grasp `cup`: the middle of the wall segment whose outside has the most room from the `others`
    cups (10 cm or more counts as free, and among free sides the one facing the robot wins), and the radial
    direction the fingers close along."""
    centre, quat = env.world.pose(cup)  # the centre of mass lies on the cup's axis
    rim_top = env.world.aabb(cup)[1][2]
    angles = geometry.segment_angles + yaw_of(quat)
    outward = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    outer_finger = centre[:2] + outward * (geometry.rim_radius + FINGER_REACH)
    other_centres = np.array([env.world.pose(name)[0][:2] for name in others])
    room = np.linalg.norm(outer_finger[:, None] - other_centres[None], axis=2).min(axis=1) - geometry.rim_radius
    facing_robot = -outward[:, 0]
    best = int(np.argmax(np.minimum(room, 0.1) + 0.01 * facing_robot))
    rim = np.array([*(centre[:2] + outward[best] * geometry.wall_radius(GRASP_DEPTH)), rim_top - GRASP_DEPTH])
    return rim, float(angles[best])
