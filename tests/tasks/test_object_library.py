"""The object library's scenes: any seed builds, each name once, in the corpus's pairings."""

from clap_core.tasks.env import TaskEnv
from clap_core.tasks.object_library import CORPUS, KINDS, ObjectLibrary


def test_every_seed_builds_a_scene_of_unique_names_even_with_more_buttons_than_button_colours():
    env = TaskEnv(ObjectLibrary(0))
    corpus = {template.format(c) for kind, (_, template) in KINDS.items() for c in CORPUS[kind]}
    buttons = 0
    try:
        for seed in range(5000, 5120):  # some draw more buttons than the three colours training shows
            env.build_scene(seed)
            names = [n for key, n in env.world.descriptions.items() if key[:-1] in KINDS or key[:-2] in KINDS]
            assert len(set(names)) == len(names) and set(names) <= corpus
            buttons = max(buttons, sum("button" in n for n in names))
    finally:
        env.close()
    assert buttons == len(CORPUS["button"])
