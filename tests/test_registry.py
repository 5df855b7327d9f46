"""The one registry of the baseline controllers (``baselines.registry``) drives the command
line, the benchmark's methods and the figures."""

from __future__ import annotations

import gymnasium as gym
import matplotlib.colors
import pytest

import affenv  # noqa: F401
from affenv.benchmark.methods import resolve
from baselines import CONTROLLERS
from baselines.evaluate import resolve_controllers
from baselines.registry import REGISTRY, VARIANTS, build_controller, controller_color


def test_every_entry_is_complete_and_its_variants_name_a_registered_base():
    for name, spec in REGISTRY.items():
        assert spec.name == name and spec.description, name
        if spec.base is None:
            assert CONTROLLERS[name] is spec.controller and spec.config is None
        else:
            assert REGISTRY[spec.base].base is None and spec.controller is CONTROLLERS[spec.base]
            assert spec.note_without_base, name
    assert set(CONTROLLERS) | set(VARIANTS) == set(REGISTRY)
    colors = [spec.color for spec in REGISTRY.values() if spec.color is not None]
    assert len(set(colors)) == len(colors) and all(map(matplotlib.colors.is_color_like, colors))


@pytest.mark.parametrize("name", list(REGISTRY))
def test_the_benchmark_and_the_command_line_take_every_entry(name):
    method = resolve(name)
    spec = REGISTRY[name]
    assert (method.name, method.description, method.batched) == (name, spec.description,
                                                                 spec.batched)
    assert resolve_controllers([name.lower()]) == [name]
    env = gym.make("affenv/ArmWall-v0")
    controller = build_controller(name, env)
    assert isinstance(controller, spec.controller)
    if spec.config is not None:
        assert controller.config == spec.config
    assert controller_color(name) == spec.color


def test_an_unknown_name_is_refused_with_the_choices():
    with pytest.raises(ValueError, match="unknown controller 'PID'.*AFFTCFIC"):
        build_controller("PID", gym.make("affenv/ArmWall-v0"))
