"""stack_blocks: stack two blocks of the named colour on the target square, among distractor blocks."""

from __future__ import annotations

import numpy as np

from ..sim.assets import load_urdf
from ..sim.assets.objects import block_urdf, flat_target_urdf
from ..sim.transforms import matrix_from_quat, quat_from_yaw, rot_z, top_down_quat, yaw_of
from ..sim.world import TABLE_HEIGHT
from .base import LanguagePlan, Task
from .colors import palette, rgba
from .registry import register
from .scene import sample_positions
from .skills import pick, place

BLOCK = 0.045
TARGET = 0.09  # side of the target square
TARGET_THICKNESS = 0.002  # flat_target_urdf's
TARGET_COLOUR = "green"  # never a block colour, so the square cannot be mistaken for a block
UNSEEN = ("magenta", "silver", "orange")  # L2 colours of this task: never in a training scene
REQUIRED = 2  # blocks of the named colour in the stack
DROP = 0.004  # a placed block is let go this far above its support
ORDINALS = ("first", "second", "third", "fourth")
TARGET_ROOM = TARGET / np.sqrt(2)  # the square's radius whatever its turn
BLOCK_ROOM = 0.05  # a block's radius plus room for the open fingers around it


def _fold(angle: float, period: float) -> float:
    """The angle equivalent to `angle` modulo `period`, in [-period/2, period/2)."""
    return (angle + period / 2) % period - period / 2


def stacking_steps(block: str, support: str) -> tuple[str, ...]:
    """The five step instructions that put `block` ("the red block") down on `support` ("the target")."""
    return (f"move above {block}", f"grasp {block}", f"lift {block}", f"move {block} above {support}",
            f"put {block} down on {support}")


def add_target(world, position, rng: np.random.Generator) -> None:
    """The flat target square, turned at random, at a table `position`."""
    quat = quat_from_yaw(rng.uniform(-np.pi / 4, np.pi / 4))
    world.add("target", load_urdf(world, flat_target_urdf((TARGET, TARGET), rgba(TARGET_COLOUR)),
                                  tuple(position + [0, 0, TARGET_THICKNESS / 2]), tuple(quat), fixed=True),
              f"{TARGET_COLOUR} target")


def add_blocks(world, names, colours, positions, rng: np.random.Generator) -> None:
    for name, colour, pos in zip(names, colours, positions):
        quat = quat_from_yaw(rng.uniform(-np.pi, np.pi))
        world.add(name, load_urdf(world, block_urdf((BLOCK,) * 3, rgba(colour)), tuple(pos + [0, 0, BLOCK / 2]),
                                  tuple(quat)), f"{colour} block")


def stack_levels(env, blocks: list[str]) -> np.ndarray:
    """Each block's level in a stack on the target square (0: on the square itself), or -1 for a block that
    is off the square or still touched by the robot."""
    world = env.world
    centre, quat = world.pose("target")
    positions = np.array([world.pose(b)[0] for b in blocks])
    local = (positions - centre) @ matrix_from_quat(quat)  # in the target's frame
    on_square = np.all(np.abs(local[:, :2]) < TARGET / 2, axis=1)
    let_go = np.array([not world.in_contact(b, "robot") for b in blocks])
    levels = np.round((positions[:, 2] - TABLE_HEIGHT - TARGET_THICKNESS - BLOCK / 2) / BLOCK).astype(int)
    return np.where(on_square & let_go, levels, -1)


def stack_block(env, block: str, support: str, steps: tuple[str, ...], objects, subtask: int = 0):
    """Keyframes that pick `block` from above and put it centred on `support` (a block or the target), turned
    to its faces; `steps` as `stacking_steps` gives them."""
    world = env.world
    pos, quat = world.pose(block)
    # blocks are square: any face pair will do, so keep the wrist near its middle
    grip_angle = _fold(yaw_of(quat), np.pi / 2)
    reach, grasp, lift, carry, put = steps
    yield from pick(pos, top_down_quat(grip_angle), (reach, grasp, lift), objects, subtask=subtask)
    # planned once the block is lifted: the gripper turns about its own axis, carrying the block's offset
    # from it around too
    grip_pos, _ = env.robot.grasp_pose()
    block_pos, block_quat = world.pose(block)
    support_pos, support_quat = world.pose(support)
    turn = _fold(yaw_of(support_quat) - yaw_of(block_quat), np.pi / 2)
    goal = np.array([support_pos[0], support_pos[1], world.aabb(support)[1][2] + BLOCK / 2 + DROP])
    release = goal - rot_z(turn) @ (block_pos - grip_pos)
    yield from place(release, top_down_quat(grip_angle + turn), (carry, put), objects, subtask=subtask)


@register
class StackBlocks(Task):
    name = "stack_blocks"
    variations = {24: "magenta", 27: "silver", 30: "gray", 33: "orange", 36: "olive", 39: "purple"}

    def instructions(self):
        c = self.param
        return [f"stack {REQUIRED} {c} blocks on the target",
                f"place {REQUIRED} of the {c} cubes on top of each other on the {TARGET_COLOUR} square",
                f"build a tower of {REQUIRED} {c} blocks on the target",
                f"put {REQUIRED} {c} blocks onto the target, one on the other"]

    def _steps(self, level: int) -> tuple[str, ...]:
        c = self.param
        support = "the target" if level == 0 else f"the {ORDINALS[level - 1]} {c} block"
        return stacking_steps(f"the {ORDINALS[level]} {c} block", support)

    def plan(self):
        return LanguagePlan((tuple(s for level in range(REQUIRED) for s in self._steps(level)),))

    def build(self, env, rng):
        world = env.world
        n_same = int(rng.integers(REQUIRED, REQUIRED + 2))
        distractors = rng.choice(palette({self.param, TARGET_COLOUR, *UNSEEN}), size=2, replace=False)
        target_xy, *spots = sample_positions(rng, [TARGET_ROOM] + [BLOCK_ROOM] * (n_same + len(distractors)))
        add_target(world, target_xy, rng)
        self.blocks = [f"{self.param}_block{i}" for i in range(n_same)]
        names = self.blocks + [f"distractor{i}" for i in range(len(distractors))]
        add_blocks(world, names, [self.param] * n_same + list(distractors), spots, rng)

    def success(self, env):
        """The named colour's blocks on the target square, let go, fill the levels 0..REQUIRED-1 of a stack."""
        return set(range(REQUIRED)) <= set(stack_levels(env, self.blocks))

    def expert(self, env):
        world = env.world
        target, _ = world.pose("target")
        remaining = sorted(self.blocks, key=lambda b: np.linalg.norm(world.pose(b)[0][:2] - target[:2]))
        support = "target"
        for level, block in enumerate(remaining[:REQUIRED]):
            objects = {f"{self.param} block": world.pose(block)[0], "target": target,
                       "support": world.pose(support)[0]}
            yield from stack_block(env, block, support, self._steps(level), objects)
            support = block
