"""The model server's batching, in this process (no Ray): requests that arrive together run as one forward and
each gets the answer it would get alone; the served policy acts as the one with the model in the task."""

import asyncio

import numpy as np
import pytest
import torch

from clap_core.policy.model_server import ModelServer, ServedStages
from clap_core.actor import RVT2

pytestmark = pytest.mark.xdist_group("test_parallel_ray")  # beside the Ray tests: one worker builds untrained_runs


class InProcess:
    """A ModelServer called as its Ray handle would be (`server.method.remote(...)`, `ray.get`), on one event loop."""

    def __init__(self, server: ModelServer):
        self.server, self.loop = server, asyncio.new_event_loop()
        self.forward_stage = type("Method", (), {"remote": lambda _, *args: self.server.forward_stage(*args)})()

    def get(self, coroutine):
        return self.loop.run_until_complete(coroutine)


def clouds(count: int, points: int = 3000):
    rng = np.random.default_rng(0)
    return [(rng.uniform([-0.3, -0.5, 0.75], [0.7, 0.5, 1.2], (points, 3)).astype(np.float32),
             rng.uniform(0, 1, (points, 3)).astype(np.float32)) for _ in range(count)]


def test_requests_arriving_together_run_as_one_batch_with_the_answers_of_one(untrained_runs):
    server = ModelServer("rvt2", {"checkpoint": str(untrained_runs / "rvt2")})
    model = server.models["checkpoint"]
    pose = np.array([0.3, 0.0, 1.1, 0, 0, 0, 1], dtype=np.float32)
    requests = []
    for points, colors in clouds(4):
        inputs = {}

        def capture(stage, views, texts, proprio):
            inputs[stage] = (views, texts, proprio)
            return model.forward_stage(stage, views, texts, proprio)

        RVT2.predict_with(model.config, model.device, capture, points, colors, "push the red button", pose, True)
        requests.append(inputs["fine"])
    alone = [model.forward_stage("fine", *request) for request in requests]

    async def together():
        return await asyncio.gather(*(server.forward_stage("checkpoint", "fine", *r) for r in requests))

    batched = asyncio.new_event_loop().run_until_complete(together())
    assert server.counters() == {"stage_requests": 4, "batches": 1, "largest_batch": 4, "answers": 0}
    for one, stacked in zip(alone, batched):
        for name in ("heatmaps", "rotation", "gripper", "collision"):
            assert torch.allclose(getattr(one, name), getattr(stacked, name), atol=1e-5)
            assert getattr(one, name).argmax() == getattr(stacked, name).argmax()


def test_a_served_model_predicts_the_models_action(untrained_runs):
    server = ModelServer("rvt2", {"checkpoint": str(untrained_runs / "rvt2")})
    model = server.models["checkpoint"]
    handle = InProcess(server)
    served = ServedStages(handle, handle, "checkpoint", RVT2, model.config)
    pose = np.array([0.3, 0.0, 1.1, 0, 0, 0, 1], dtype=np.float32)
    for points, colors in clouds(2):
        local = model.predict(points, colors, "push the red button", pose, False)
        remote = served.predict(points, colors, "push the red button", pose, False)
        assert remote.action == local.action
    assert server.counters()["stage_requests"] == 4  # coarse and fine, twice
