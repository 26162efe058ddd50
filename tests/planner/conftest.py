"""One small dataset and one tiny processor for every planner test (collecting and training the tokenizer
cost seconds; each test then builds only what it needs)."""

import pytest

from clap_core.data.collect import CollectConfig, collect
from clap_core.planner.model import tiny_processor

TASKS = ("push_button+0", "open_drawer+0")
IMAGE_SIZE = 56  # px per view in the tests: 2 x 2 merged tokens, 4 image tokens a view


@pytest.fixture(scope="session")
def data_dir(tmp_path_factory):
    """Two episodes of each of two variations (64 px cameras, 2 follow-ups) and two object scenes each."""
    root = tmp_path_factory.mktemp("planner_data")
    list(collect(root, CollectConfig(tasks=TASKS, episodes_per_variation=2, image_size=64, followup_observations=2))[1])
    list(collect(root, CollectConfig(tasks=TASKS, object_scenes=2, image_size=64))[1])
    return root


@pytest.fixture(scope="session")
def processor():
    return tiny_processor(IMAGE_SIZE)
