import pytest

from clap_core.errors import UnknownTaskError
from clap_core.tasks.levels import L2, L3, L4, TRAIN
from clap_core.tasks.registry import is_implemented, level_variations, resolve


def test_levels_hold_gembench_counts():
    assert (len(TRAIN), len(L2), len(L3), len(L4)) == (31, 28, 21, 12)
    assert len(set(TRAIN + L2 + L3 + L4)) == 92


def test_every_variation_of_every_level_is_implemented():
    assert [v for v in TRAIN + L2 + L3 + L4 if not is_implemented(v)] == []


@pytest.mark.parametrize("name, expected", [
    ("open_drawer+2", "open_drawer+2"),
    ("open_drawer", "open_drawer+0"),
    ("Open Drawer", "open_drawer+0"),
    ("push the navy button", "push_button+3"),
    ("pick_and_lift+7", "pick_and_lift+7"),
])
def test_names_resolve_leniently(name, expected):
    assert resolve(name) == expected


def test_unknown_name_suggests_the_closest():
    with pytest.raises(UnknownTaskError, match="did you mean open_drawer") as info:
        resolve("open drawr")
    assert info.value.exit_code == 2


def test_unknown_variation_is_an_error():
    with pytest.raises(UnknownTaskError):
        resolve("push_button+99")


def test_unknown_level_is_an_error():
    with pytest.raises(UnknownTaskError, match="unknown level"):
        level_variations("l7")
