"""push_buttons4: four buttons with bases of different colours; press the named ones, in the named order.

As GemBench's: +1 navy then teal, +2 green, yellow, rose, +3 maroon, blue, orange, magenta; the colour is on
each button's base (push_button's buttons), and the buttons not named have bases of other colours.

Long-horizon: one sub-task per named button. The order of presses is physical state over time, so the
scene watches the caps after every physics step and notes when each first goes down; success then asks
that exactly the named buttons are down and went down in the named order.
"""

from __future__ import annotations

from .base import LanguagePlan, Task
from .colors import in_words, palette
from .push_button import BUTTON_ROOM, add_button, cap_top, is_pressed, press, press_steps
from .registry import register
from .scene import sample_positions
from .skills import keyframe, up

BUTTONS = 4
RISE = 0.05  # straight up off a pressed cap before moving on: the fingers start in contact with it
NOT_DISTRACTORS = ("red", "black")  # a red base melts into the red cap, a black one into the shadows


@register
class PushButtons4(Task):
    name = "push_buttons4"
    variations = {1: ("navy", "teal"), 2: ("green", "yellow", "rose"), 3: ("maroon", "blue", "orange", "magenta")}

    def instructions(self):
        order = self.param
        first, rest = order[0], order[1:]
        # GemBench's three, then paraphrases of this project's
        return [", then ".join(f"push the {c} button" for c in order),
                ", then ".join(f"press the {c} button" for c in order),
                f"push down the button with the {first} base, " + ", ".join(f"then the {c} one" for c in rest),
                f"press the buttons in this order: {', '.join(order)}",
                f"press the {in_words(order)} buttons one after the other, in that order"]

    def plan(self):
        return LanguagePlan(tuple(press_steps(c) for c in self.param))

    def build(self, env, rng):
        others = rng.choice(palette({*self.param, *NOT_DISTRACTORS}), size=BUTTONS - len(self.param), replace=False)
        colours = [*self.param, *others]
        self.caps = {c: add_button(env, f"{c}_button", c, pos, rng)
                     for c, pos in zip(colours, sample_positions(rng, [BUTTON_ROOM] * BUTTONS))}
        self.press_order: list[str] = []

        def note_presses():
            for c, cap in self.caps.items():
                if c not in self.press_order and is_pressed(env, f"{c}_button", cap):
                    self.press_order.append(c)

        env.on_sim_step(note_presses)

    def success(self, env):
        down = {c for c, cap in self.caps.items() if is_pressed(env, f"{c}_button", cap)}
        return down == set(self.param) and tuple(self.press_order) == self.param

    def expert(self, env):
        for subtask, (colour, steps) in enumerate(zip(self.param, self.plan().subtasks)):
            top = cap_top(env, f"{colour}_button", self.caps[colour])
            objects = {f"button with the {colour} base": top}
            yield from press(top, steps, objects, subtask)
            if subtask + 1 < len(self.param):
                gripper, quat = env.robot.grasp_pose()
                yield keyframe(up(gripper, RISE), quat, False, steps[-1], objects, ignore_collisions=True,
                               subtask=subtask)
