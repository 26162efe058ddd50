"""One model server per GPU for `clap evaluate --ray`: a Ray actor holds a learned policy's models (CLAP's planner
and actor, or RVT-2) and answers the model calls of every simulator task, instead of each task loading its own copy.

The simulator tasks keep the env, the cameras, the motion planner, the point-cloud fusion and view rendering and
the policy's episode state; they build the same ClapPolicy / Rvt2Policy with clients in place of the models
(`served_models`), so the policy code is the one that runs without a server:
  - `ServedStages` stands for an Actor or an RVT2: its `predict` is the model's own (`predict_with`), the stage
    forwards ("fine", RVT-2's "coarse") go to the server;
  - `ServedPlanner` stands for a Planner: sessions run in the task, each answer (`Decoder.answer`) on the server.

Batching: stage requests that arrive while the server is busy are stacked by (model, stage) and run as one forward
(`Actor.forward_stage` on (B, V, C, R, R) views, one text and proprioception row each); a request that finds the
server idle runs at once, alone, so an idle server adds no wait. The planner's answers are decoded one conversation
at a time (grammar-constrained decoding steps one KV cache per conversation), between the stage batches.
Every request runs on the server's one model thread, in arrival order; its asyncio loop only queues.
"""

from __future__ import annotations

import asyncio
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields

import torch

from ..actor.heads import HeadOutput
from ..errors import ClapError, CorruptDataError, UsageError
from ..geometry import ViewGeometry
from ..planner.prompts import Conversation
from ..planner.session import PlannerSession
from .registry import load_models

# a server that dies (out of memory, a lost node) is restarted and the calls it held are retried: forwards are
# pure functions of their inputs
SERVER_RESTARTS = 2


@dataclass
class Stats:
    stage_requests: int = 0  # stage forwards asked for
    batches: int = 0  # stage forwards run (stacked requests count once)
    largest_batch: int = 0
    answers: int = 0  # planner answers decoded


class ModelServer:
    """The models of one learned policy on one device (the Ray actor's class: `start_servers`)."""

    def __init__(self, policy: str, options: dict, device: str = "cpu", decoding: str = "grammar"):
        try:
            self.models, self.load_failure = load_models(policy, device=device, decoding=decoding, **options), None
        except ClapError as e:  # a damaged or foreign model folder: the driver says so in one line (`start_servers`);
            # raised here it would be Ray's traceback of an actor that died in its constructor, restarted twice
            self.models, self.load_failure = {}, (type(e).__name__, str(e))
        self.stats = Stats()
        self._waiting: list[tuple[str, str, dict, str, torch.Tensor, asyncio.Future]] = []
        self._draining: asyncio.Task | None = None
        self._thread = ThreadPoolExecutor(max_workers=1)  # the model thread: one request at a time

    def failure(self) -> tuple[str, str] | None:
        """Why the models did not load (the error's class name and message), or None."""
        return self.load_failure

    def describe(self) -> dict:
        """What the clients need, by option: the model class and its config (no weights)."""
        return {key: (type(model).__name__, model.config) for key, model in self.models.items()}

    def counters(self) -> dict:
        return {f.name: getattr(self.stats, f.name) for f in fields(Stats)}

    async def forward_stage(self, model: str, stage: str, views: dict, texts: list[str],
                            proprio: torch.Tensor) -> HeadOutput:
        """One rendering's stage forward (batch of one in, batch of one out), stacked with the requests that
        wait beside it."""
        future = asyncio.get_running_loop().create_future()
        self._waiting.append((model, stage, views, texts[0], proprio, future))
        self.stats.stage_requests += 1
        if self._draining is None or self._draining.done():
            self._draining = asyncio.ensure_future(self._drain())
        return await future

    async def _drain(self) -> None:
        loop = asyncio.get_running_loop()
        while self._waiting:
            batch, self._waiting = self._waiting, []
            groups: dict[tuple[str, str], list] = {}
            for request in batch:
                groups.setdefault(request[:2], []).append(request)
            for (model, stage), requests in groups.items():
                try:
                    outputs = await loop.run_in_executor(self._thread, self.run_batch, model, stage,
                                                         [r[2:5] for r in requests])
                except Exception as e:  # every caller of the batch hears of it
                    for request in requests:
                        request[5].set_exception(e)
                    continue
                for request, output in zip(requests, outputs):
                    request[5].set_result(output)

    def run_batch(self, model: str, stage: str, requests: list[tuple[dict, str, torch.Tensor]]) -> list[HeadOutput]:
        """Stage `stage` of model `model` on the stacked (views, text, proprio) requests, split back per request."""
        served = self.models[model]
        device = served.device
        views = {name: torch.cat([r[0][name] for r in requests]).to(device) for name in requests[0][0]}
        proprio = torch.cat([r[2] for r in requests]).to(device)
        output = served.forward_stage(stage, views, [r[1] for r in requests], proprio)
        self.stats.batches += 1
        self.stats.largest_batch = max(self.stats.largest_batch, len(requests))
        parts = {f.name: getattr(output, f.name) for f in fields(HeadOutput)}
        return [HeadOutput(**{name: None if value is None else value[i:i + 1].cpu() for name, value in parts.items()})
                for i in range(len(requests))]

    async def answer(self, conversation: Conversation, sample: bool = False, seed: int = 0):
        """The planner's answer to one conversation (`Decoder.answer`), on the model thread."""
        self.stats.answers += 1
        decoder = self.models["planner"].decoder
        return await asyncio.get_running_loop().run_in_executor(
            self._thread, lambda: decoder.answer(conversation, sample, seed=seed))


class ServedStages:
    """An Actor's or RVT2's stand-in in a simulator task: `predict` as the model's, its stage forwards on the server."""

    def __init__(self, ray, server, key: str, model_class, config):
        self.ray, self.server, self.key, self.config = ray, server, key, config
        self.model_class = model_class

    def forward_stage(self, stage: str, views: dict, texts: list[str], proprio: torch.Tensor) -> HeadOutput:
        return self.ray.get(self.server.forward_stage.remote(self.key, stage, views, texts, proprio))

    @torch.no_grad()
    def predict(self, *args, **kwargs):
        return self.model_class.predict_with(self.config, torch.device("cpu"), self.forward_stage, *args, **kwargs)


class ServedDecoder:
    """`Decoder.answer` on the server."""

    def __init__(self, ray, server):
        self.ray, self.server = ray, server

    def answer(self, conversation: Conversation, sample: bool = False, seed: int = 0):
        return self.ray.get(self.server.answer.remote(conversation, sample, seed))


class ServedPlanner:
    """A Planner's stand-in in a simulator task: what its sessions read (config, geometry, decoder), the answers
    decoded on the server."""

    def __init__(self, ray, server, config):
        self.config, self.geometry = config, ViewGeometry(resolution=config.image_size)
        self.decoder = ServedDecoder(ray, server)

    def session(self, instruction: str, seed: int = 0) -> PlannerSession:
        return PlannerSession(self, instruction, seed)


def served_models(server) -> dict:
    """Clients of the server's models by option, for `make_policy(models=...)`."""
    import ray
    from ..actor import RVT2, Actor

    classes = {"Actor": Actor, "RVT2": RVT2}
    clients = {}
    for key, (name, config) in ray.get(server.describe.remote()).items():
        clients[key] = ServedPlanner(ray, server, config) if key == "planner" else \
            ServedStages(ray, server, key, classes[name], config)
    return clients


def start_servers(ray, count: int, policy: str, options: dict, device: str, decoding: str) -> list:
    """`count` model servers, each with one CPU and, on CUDA, one GPU; ready (models loaded) when this returns."""
    remote = ray.remote(num_cpus=1, num_gpus=1 if device == "cuda" else 0, max_restarts=SERVER_RESTARTS,
                        max_task_retries=SERVER_RESTARTS)(ModelServer)
    servers = [remote.remote(policy, options, device, decoding) for _ in range(count)]
    failures = [f for f in ray.get([server.failure.remote() for server in servers]) if f is not None]
    if failures:  # a model that does not load fails here, once, as it would without Ray
        for server in servers:
            ray.kill(server)
        kind, message = failures[0]
        raise _ERRORS.get(kind, ClapError)(f"the model server could not load the {policy} policy's models: {message}")
    return servers


_ERRORS = {cls.__name__: cls for cls in (ClapError, CorruptDataError, UsageError)}  # the exit code follows the class


def server_count(ray, requested: int | None, device: str) -> int:
    """How many servers to start: `requested`, or one per GPU of the cluster on CUDA (one on CPU); refused where
    the cluster cannot hold them and still run a simulator task."""
    resources = ray.cluster_resources()
    gpus, cpus = int(resources.get("GPU", 0)), int(resources.get("CPU", 0))
    count = requested if requested is not None else (max(gpus, 1) if device == "cuda" else 1)
    if device == "cuda" and count > gpus:
        raise UsageError(f"--model-servers {count} with --device cuda needs {count} GPUs; the Ray cluster has {gpus}")
    if count >= cpus:
        raise UsageError(f"--model-servers {count}: each server takes a CPU and the Ray cluster has {cpus}, "
                         "none left for the simulator tasks")
    return count


def served_counters(ray, servers: list) -> dict:
    """The servers' counters together: requests and answers summed, the largest batch."""
    each = ray.get([server.counters.remote() for server in servers])
    return {"servers": len(servers), **{name: (max if name == "largest_batch" else sum)(c[name] for c in each)
                                        for name in each[0]}}
