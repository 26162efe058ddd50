"""take_shoes_out_of_box: open the shoe box's lid, then take out each of the two shoes lying in it head to
toe and set it down on the table beside the box."""

from __future__ import annotations

import numpy as np

from ..sim.assets.box_lid import BoxParams
from ..sim.assets.shoes import ShoeParams, shoe_urdf
from ..sim.assets.urdf import load_urdf
from ..sim.robot import HOME
from ..sim.transforms import gripper_quat, quat_from_yaw, rot_z, yaw_of
from .base import LanguagePlan
from .open_box import LiddedBoxTask
from .registry import register
from .skills import pick, place

SHOE = ShoeParams()
# Shoes lie along the box's depth (x), side by side across it. An open finger reaches 5 cm from the centre
# line of the shoe it pinches: the other shoe and the walls stay beyond that.
SHOE_SPACING = 0.085  # between the shoes' centre lines
SHOE_TO_WALL = 0.0625  # from a shoe's centre line to the inner side wall
END_GAP = 0.02  # between a shoe's ends and the walls
WALL = 0.01
SHOE_BOX = BoxParams(size=(SHOE.length + 2 * (END_GAP + WALL), SHOE_SPACING + 2 * (SHOE_TO_WALL + WALL),
                           WALL + SHOE.height + 0.015),  # the closed lid clears the shoes
                     wall=WALL, lid_thickness=0.012, body_rgba=(0.93, 0.50, 0.16, 1.0),
                     lid_rgba=(0.96, 0.60, 0.24, 1.0), tab_rgba=(0.25, 0.25, 0.27, 1.0))
SHOE_JITTER = 0.01  # m along the box's depth, where each shoe lies
# RLBench checks only the shoes and an empty gripper; this project also wants the lid left open, not fallen shut
LID_OPEN_ANGLE = np.radians(60.0)
LIFT_LID_TO = np.radians(90.0)  # upright over the back wall, clear of the hand reaching the far heel
LID_STEP = np.radians(15.0)  # six chords (3 mm off the arc at the tab): the episode stays within 25 keyframes
# The hand reaches 3.5 cm above the grasp point and 10.6 cm to either side of it along the fingers' axis.
GRIP_DEPTH = 0.015  # fingertips below the collar's top: the palm passes 5 mm above the box's walls
CARRY_HEIGHT = 0.15  # lift above the grasp: the shoe's sole clears the walls
SET_DOWN_GAP = 0.09  # between the box's side and a shoe set down beside it: the hand clears the box's rim
RELEASE_HEIGHT = 0.005  # the sole above the table when the fingers open


@register
class TakeShoesOutOfBox(LiddedBoxTask):
    """L4 long horizon: three sub-tasks (open the box, take out the first shoe, take out the second). The
    first shoe is the one on the box's -y half; each is set down on its own side of the box."""

    name = "take_shoes_out_of_box"
    variations = {0: SHOE_BOX}
    # room on both sides of the box for a shoe, within the workspace and the Panda's reach
    placement = ((0.22, -0.06), (0.30, 0.06))

    def instructions(self):
        return ["take the shoes out of the box", "open the shoe box and take both shoes out",
                "lift the lid and put the two shoes from the box on the table",
                "take both shoes out of the box and set them down beside it"]

    def plan(self):
        def take_out(which):
            return (f"move above the {which} shoe", f"grasp the {which} shoe", f"lift the {which} shoe out of the box",
                    f"move the {which} shoe beside the box", f"put the {which} shoe down on the table")

        return LanguagePlan((("move beside the box lid", "grasp the edge of the lid", "lift the lid open",
                              "let go of the lid"), take_out("first"), take_out("second")))

    def build(self, env, rng):
        # no dry run of the expert here: it needs the shoes, which go in after the box
        box = self.box = self.load_placed_box(env, rng)
        env.world.add("box", box.body)
        heel_to_front = rng.random() < 0.5  # which way the head-to-toe pair lies
        self.shoes = []
        for index, (name, side) in enumerate((("first_shoe", -1.0), ("second_shoe", 1.0))):
            centre = (rng.uniform(-SHOE_JITTER, SHOE_JITTER), side * SHOE_SPACING / 2, WALL + SHOE.height / 2 + 0.001)
            yaw = box.yaw + (0.0 if heel_to_front == (index == 0) else np.pi)
            body = load_urdf(env.world, shoe_urdf(SHOE), tuple(box.to_world(centre)), tuple(quat_from_yaw(yaw)))
            self.shoes.append(env.world.add(name, body))
        beside = SHOE_BOX.size[1] / 2 + SET_DOWN_GAP + SHOE.sole_width / 2
        self.set_down_at = [box.to_world((0.0, side * beside, SHOE.height / 2 + RELEASE_HEIGHT))
                            for side in (-1.0, 1.0)]

    def success(self, env):
        return (self.box.angle(env.world) > LID_OPEN_ANGLE
                and all(self._set_down_outside(env, shoe) for shoe in self.shoes))

    def _set_down_outside(self, env, shoe: int) -> bool:
        """The shoe rests on the table, let go of, and not over the box."""
        world = env.world
        return (world.in_contact(shoe, "table") and not world.in_contact(shoe, "robot")
                and not self.box.footprint_contains(world.pose(shoe)[0]))

    def _objects(self, env, shoe: int) -> dict[str, np.ndarray]:
        world = env.world
        return {"box": self.box.position, world.descriptions[world.name_of(shoe)]: world.pose(shoe)[0]}

    @staticmethod
    def _least_turn_top_down(env, position, closing_angle: float) -> np.ndarray:
        """Of the two top-down orientations whose fingers close along `closing_angle` (half a turn apart),
        the one the arm reaches at `position` with the least joint motion: after the lid's side grasp the
        wrist is rolled far from its usual top-down angle."""
        start = env.robot.joints()
        candidates = [gripper_quat((0.0, 0.0, -1.0), (np.cos(a), np.sin(a), 0.0))
                      for a in (closing_angle, closing_angle + np.pi)]

        def joint_motion(quat) -> float:
            q = env.robot.inverse(position, quat, [start, np.asarray(HOME)])
            return np.inf if q is None else float(np.abs(q - start).max())

        return min(candidates, key=joint_motion)

    def expert(self, env):
        world = env.world
        (reach_lid, grasp_lid, lift_lid, let_go), *take_outs = self.plan().subtasks
        side = self.tab_side(env)
        yield from self.take_tab(env, side, (reach_lid, grasp_lid))
        yield from self.swing_lid(env, side, LIFT_LID_TO, lift_lid, max_step=LID_STEP)
        yield from self.let_go_of_tab(env, side, let_go)

        for subtask, (shoe, target, steps) in enumerate(zip(self.shoes, self.set_down_at, take_outs), start=1):
            centre, quat = world.pose(shoe)
            yaw = yaw_of(quat)
            grasp = centre + rot_z(yaw) @ SHOE.collar_point(GRIP_DEPTH)
            hand = self._least_turn_top_down(env, grasp, yaw + np.pi / 2)
            yield from pick(grasp, hand, steps[:3], self._objects(env, shoe), lift=CARRY_HEIGHT, subtask=subtask)
            # set down where the shoe hangs now: the hand keeps its offset from the held shoe
            held_offset = env.robot.grasp_pose()[0] - world.pose(shoe)[0]
            yield from place(target + held_offset, hand, steps[3:], self._objects(env, shoe), approach=CARRY_HEIGHT,
                             subtask=subtask)
