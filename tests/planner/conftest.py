"""The tests' shared dataset (tests/conftest.py) and one tiny processor for every planner test (training the tokenizer
cost seconds; each test then builds only what it needs)."""

import pytest

from clap_core.planner.model import tiny_processor

IMAGE_SIZE = 56  # px per view in the tests: 2 x 2 merged tokens, 4 image tokens a view


@pytest.fixture(scope="session")
def data_dir(two_task_dataset):
    return two_task_dataset


@pytest.fixture(scope="session")
def processor():
    return tiny_processor(IMAGE_SIZE)
