"""L3 appliances: the new instances differ from the trained ones, and the reverse actions use the
trained ones."""

import numpy as np
import pytest

from clap_core.tasks.registry import make_task

NEW_INSTANCES = {"close_fridge2+0": "close_fridge+0", "close_microwave2+0": "close_microwave+0",
                 "close_laptop_lid2+0": "close_laptop_lid+0"}
REVERSE_ACTIONS = {"open_fridge+0": "close_fridge+0", "open_microwave+0": "close_microwave+0",
                   "open_laptop_lid+0": "close_laptop_lid+0"}


@pytest.mark.parametrize("new, trained", NEW_INSTANCES.items())
def test_new_instance_differs_from_trained_one(new, trained):
    a, b = make_task(new).appliance, make_task(trained).appliance
    assert a.name == b.name  # the same kind of appliance...
    assert np.abs(np.subtract(a.size, b.size)).max() > 0.02  # ...clearly larger or smaller
    assert a.urdf != b.urdf


@pytest.mark.parametrize("reverse, trained", REVERSE_ACTIONS.items())
def test_reverse_action_uses_the_trained_part(reverse, trained):
    """The other action on a trained part: the same asset, starting shut instead of open."""
    assert make_task(reverse).appliance == make_task(trained).appliance
    assert make_task(reverse).initial_angle == (0.0, 0.0)
