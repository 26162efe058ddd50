"""put_items_in_drawer (L4): open the named drawer, then put three items into it in the named order.

As GemBench's: the items are a block, a cylinder and a crescent moon; +0 bottom drawer, block, cylinder, moon;
+2 top drawer, block, cylinder, moon; +4 middle drawer, block, moon, cylinder. GemBench names no colours;
the items here have one each (ITEM_COLOURS), the same in every variation.
Long-horizon: the first sub-task opens the drawer (open_drawer's reach-grasp-pull, then letting go of the
handle); each further one picks an item from the table and puts it into the drawer, side by side with the
items before it. The chest is the training one made wider and deeper, with stiffer slides
(cabinet.LARGE_CHEST_OF_DRAWERS).
"""

from __future__ import annotations

import numpy as np

from ..sim.assets import load_urdf
from ..sim.assets.cabinet import LARGE_CHEST_OF_DRAWERS, Cabinet
from ..sim.assets.shapes import GraspableObject, block_object, cylinder_object, moon_object
from ..sim.robot import BASE_POSITION, TOP_DOWN
from ..sim.transforms import gripper_quat, matrix_from_quat, quat_from_yaw, rot_z
from .base import LanguagePlan
from .colors import rgba
from .open_drawer import OPEN, PRE_GRASP, OpenDrawer, handle_approach, pull_open, pull_open_steps
from .registry import register
from .scene import sample_positions
from .skills import keyframe, pick, up

PULL_LENGTH = 0.22  # m the drawer is pulled out, of its 0.24 m travel
SLOTS = (-0.11, 0.0, 0.11)  # m across the drawer from its middle, one per item in order
# m behind the drawer front's outer face where items go down: the hand (3.2 cm thick that way) clear of the
# front, the largest item (the 8 cm moon) inside it, the wrist (10 cm around the hand's axis) clear of the
# handles above
SLOT_BEHIND_FRONT = 0.065
ITEM_COLOURS = {"block": "blue", "cylinder": "yellow", "moon": "red"}
MAKERS = {"block": block_object, "cylinder": cylinder_object, "moon": moon_object}
LIFT = (0.15, 0.30)  # m an item is lifted, at least and at most
RETREAT_OUT = 0.12  # m the open hand backs out from above an item let go: the wrist beyond the drawer's front
CLEARANCE = 0.04  # m an item is carried above the drawer front's top before it goes down, and the hand backs off
DROP = 0.01  # m above the drawer's floor an item is let go
ITEM_MARGIN = 0.03  # m between items on the table: room for the open fingers
ITEM_REGION = ((0.05, -0.42), (0.40, 0.42))  # near enough to lift an item high, and the arm above it clear of the chest
KEEP_CLEAR = 0.30  # m before the chest where items may not stand: the drawer slides out there, the hand pulls
ARM_ROOM = 0.04  # m more around the chest and the open drawer, for the arm reaching down to an item


def top_down(closing, position) -> np.ndarray:
    """A top-down hand at `position` closing along `closing`, in the sense that keeps the last wrist joint
    mid-range: the home pose's, turned with the arm towards the position (the fingers are symmetric)."""
    bearing = np.arctan2(position[1] - BASE_POSITION[1], position[0] - BASE_POSITION[0])
    central = rot_z(bearing) @ matrix_from_quat(TOP_DOWN)[:, 1]
    closing = np.asarray(closing, dtype=np.float64)
    return gripper_quat((0.0, 0.0, -1.0), closing if np.dot(closing, central) >= 0 else -closing)


@register
class PutItemsInDrawer(OpenDrawer):
    name = "put_items_in_drawer"
    # (drawer, items in order), GemBench's
    variations = {0: ("bottom", ("block", "cylinder", "moon")),
                  2: ("top", ("block", "cylinder", "moon")),
                  4: ("middle", ("block", "moon", "cylinder"))}
    cabinet_spec = LARGE_CHEST_OF_DRAWERS
    # The chest stands to one side, facing the robot's base give or take 5 degrees; the items stand on the
    # other side, where the drawer does not slide out. From the robot's base to the middle of the chest's front,
    # per drawer: near enough for a hand above the open drawer, far enough for the arm pulling it out.
    front_distance = {"bottom": (0.78, 0.80), "middle": (0.77, 0.79), "top": (0.73, 0.75)}
    cabinet_bearing = (np.radians(18), np.radians(24))  # to the left or right of straight ahead
    cabinet_turn = (-np.radians(5), np.radians(5))

    @property
    def drawer_name(self) -> str:
        return self.param[0]

    @property
    def items(self) -> tuple[str, ...]:
        return self.param[1]

    def item_object(self, item: str) -> GraspableObject:
        return MAKERS[item](rgba(ITEM_COLOURS[item]))

    def instructions(self):
        d, (a, b, c) = self.param
        # GemBench's first three, then paraphrases of this project's
        return [f"put the {a} in the {d} drawer, then the {b} and then the {c}",
                f"put the {a} away in the {d} drawer, then put the {b} and then put the {c}",
                f"open the {d} drawer and place the {a} inside of it, then place the {b} inside and finally the {c}",
                f"open the {d} drawer and put the {a}, the {b} and the {c} in it, in that order",
                f"pull the {d} drawer open, then put in the {a}, then the {b}, then the {c}",
                f"open the {d} drawer and place the {a}, the {b} and then the {c} inside",
                f"put the {a}, the {b} and the {c} into the {d} drawer one after the other, after opening it"]

    def _item_steps(self, item: str) -> tuple[str, ...]:
        d = self.drawer_name
        return (f"move above the {item}", f"grasp the {item}", f"lift the {item}",
                f"move the {item} above the {d} drawer", f"put the {item} in the {d} drawer")

    def plan(self):
        d = self.drawer_name
        return LanguagePlan(((*pull_open_steps(d), f"let go of the handle of the {d} drawer"),
                             *(self._item_steps(item) for item in self.items)))

    def build(self, env, rng):
        distance = rng.uniform(*self.front_distance[self.drawer_name]) + self.cabinet_spec.carcass.outer_depth / 2
        bearing = rng.choice((-1, 1)) * rng.uniform(*self.cabinet_bearing)
        xy = np.asarray(BASE_POSITION[:2]) + distance * np.array([np.cos(bearing), np.sin(bearing)])
        self.cabinet = Cabinet(env.world, self.cabinet_spec, xy, bearing + rng.uniform(*self.cabinet_turn))
        self.objects = {name: self.item_object(name) for name in self.items}
        spots = sample_positions(rng, [o.footprint for o in self.objects.values()], region=ITEM_REGION,
                                 margin=ITEM_MARGIN, taken=self.cabinet.keep_out_discs(KEEP_CLEAR, ARM_ROOM))
        for (name, item), spot in zip(self.objects.items(), spots):
            quat = quat_from_yaw(rng.uniform(-np.pi, np.pi))
            env.world.add(name, load_urdf(env.world, item.urdf, tuple(spot + [0, 0, item.rest_height]), tuple(quat)),
                          f"{ITEM_COLOURS[name]} {name}")

    def success(self, env):
        """The drawer is open and every item lies in it, let go."""
        return self.cabinet.opening(self.drawer) > OPEN and all(
            self.cabinet.drawer_contains(self.drawer, env.world.pose(name)[0]) and not env.holding(name)
            for name in self.items)

    def expert(self, env):
        cabinet, drawer, world = self.cabinet, self.drawer, env.world
        plan = self.plan().subtasks
        objects = {f"{self.drawer_name} drawer handle": cabinet.handle(drawer)[0],
                   **{name: world.pose(name)[0] for name in self.items}}
        *pull_steps, let_go = plan[0]
        yield from pull_open(cabinet, drawer, tuple(pull_steps), objects, PULL_LENGTH)
        hand, quat = env.robot.grasp_pose()
        yield keyframe(hand, quat, True, let_go, objects, ignore_collisions=True)
        # the open hand backs off the handle the way it came, so that swinging away it does not push the drawer
        approach = handle_approach(cabinet, drawer)[2]
        yield keyframe(hand - PRE_GRASP * approach, quat, True, let_go, objects, ignore_collisions=True)

        # items go down in a row across the drawer; the fingers close across it, so that the hand, 21 cm wide
        # that way, stays out of the carcass
        origin, rot = cabinet.drawer_frame(drawer)
        (_, _, floor), (_, _, front_top) = cabinet.spec.tray_interior(drawer)
        above = front_top - floor + CLEARANCE - DROP  # from where an item is let go to where it is carried
        across = rot[:, 1]
        outward = -rot[:, 0]

        def release_position(slot: float, held_height: float) -> np.ndarray:
            # read from the drawer where it is now: a brush of the arm's or of a carried item's may have moved it
            return up(cabinet.drawer_to_world(drawer, [SLOT_BEHIND_FRONT, slot, floor]), DROP + held_height)

        for subtask, (name, slot) in enumerate(zip(self.items, SLOTS), start=1):
            item = self.objects[name]
            pos, item_quat = world.pose(name)
            objects = {**objects, name: pos, f"{self.drawer_name} drawer": origin}
            item_rot = matrix_from_quat(item_quat)
            closing = item_rot @ [np.cos(item.closing_angle), np.sin(item.closing_angle), 0.0]
            bottom = pos[2] - item.rest_height
            grasp = pos + item_rot @ np.asarray(item.grasp_point)
            # lifted about as high as it is carried over the drawer (as far as the arm reaches straight up): the
            # arm then swings it across above the drawer's walls
            carried = release_position(slot, grasp[2] - bottom)[2] + above
            reach, take, lift, carry, put = self._item_steps(name)
            yield from pick(grasp, top_down(closing, grasp), (reach, take, lift), objects,
                            lift=float(np.clip(carried - grasp[2], *LIFT)), subtask=subtask)
            # how high above its bottom the hand holds the item, read once it is lifted
            held_height = env.robot.grasp_pose()[0][2] - (world.pose(name)[0][2] - item.rest_height)
            place_quat = top_down(across, release_position(slot, held_height))
            yield keyframe(up(release_position(slot, held_height), above), place_quat, False, carry, objects,
                           subtask=subtask)
            release = release_position(slot, held_height)
            yield keyframe(release, place_quat, True, put, objects, ignore_collisions=True, subtask=subtask)
            # up and out over the drawer's front, so that the arm swinging to the next item passes clear of it
            yield keyframe(up(release, above) + RETREAT_OUT * outward, place_quat, True, put, objects,
                           ignore_collisions=True, subtask=subtask)
