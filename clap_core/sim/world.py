"""The PyBullet world: one physics client, a table, a fixed physics rate and named bodies."""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pybullet as pb
import pybullet_data

from ..errors import UsageError
from ..quiet import silenced_output
from .assets import box_urdf, load_urdf

TABLE_HEIGHT = 0.752  # table top z, as in RLBench, so that GemBench's scene bounds apply unchanged
TABLE_CENTER = (0.25, 0.0)
TABLE_SIZE = (1.2, 1.4)  # x, y
SCENE_BOUNDS = ((-0.3, -0.5, 0.6), (0.7, 0.5, 1.6))  # GemBench / RVT-2 workspace cube, metres


@dataclass(frozen=True)
class PhysicsConfig:
    rate_hz: int = 240
    solver_iterations: int = 100
    settle_steps: int = 120


# what draws the camera images: PyBullet's CPU TinyRenderer (the default), or its EGL plugin (OpenGL: a GPU's
# driver, else Mesa's software rasteriser). Their pixels differ (bench/results/render.md), so a dataset and an
# evaluation record theirs.
RENDERERS = ("tiny", "egl")

# PyBullet's EGL plugin makes a client's OpenGL context current only when it creates it (pybullet 3.2.7), so every
# client of a process draws with the context made last, which holds the shapes loaded since: a client draws its
# scene right only if it was loaded after the newest EGL client was made (World.reset reloads it), and every client
# draws wrong (the last image again, or a segfault) once one has disconnected, which leaves no context current.
# So a scene older than the newest client refuses to be drawn, and an EGL client disconnects with the last one.
_egl_clients_made = 0
_live_egl_clients: set[int] = set()
_closed_egl_clients: list[int] = []


def check_renderer(renderer: str) -> None:
    """A UsageError unless `renderer` works here: one of RENDERERS (egl: if a client loads its plugin)."""
    if renderer != "tiny":
        World(renderer=renderer).close()


class World:
    """Owns a PyBullet client in DIRECT mode. Every pybullet call of the project goes through `self.client`.
    `renderer` (RENDERERS) draws its camera images; an egl that cannot load is a UsageError."""

    def __init__(self, physics: PhysicsConfig = PhysicsConfig(), renderer: str = "tiny"):
        if renderer not in RENDERERS:
            raise UsageError(f"unknown renderer {renderer!r}; available: tiny (PyBullet's CPU renderer, the default), "
                             "egl (its EGL plugin: OpenGL on a GPU, else a software rasteriser)")
        self.physics = physics
        self.renderer = renderer  # the cameras' intrinsics depend on it: clap_core.sim.cameras.SAMPLE_OFFSETS
        self.client = pb.connect(pb.DIRECT)
        if renderer == "egl":
            self._load_egl()
        self.bodies: dict[str, int] = {}
        self.descriptions: dict[str, str] = {}
        self.step_callbacks: list[Callable[[], None]] = []
        self.sim_time = 0.0
        self.reset()

    # ----------------------------------------------------------------- lifecycle
    def reset(self) -> None:
        """Empty the world and put back the table."""
        c = self.client
        pb.resetSimulation(physicsClientId=c)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=1.0 / self.physics.rate_hz,
            numSolverIterations=self.physics.solver_iterations,
            deterministicOverlappingPairs=1,
            physicsClientId=c,
        )
        pb.setGravity(0, 0, -9.81, physicsClientId=c)
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=c)
        self.bodies = {}
        self.descriptions: dict[str, str] = {}
        self.sim_time = 0.0
        self.scene_context = _egl_clients_made  # the EGL context that holds this scene's shapes
        floor = pb.loadURDF("plane.urdf", physicsClientId=c)
        self.add("floor", floor)
        tx, ty = TABLE_SIZE
        table = load_urdf(
            self,
            box_urdf("table", (tx, ty, 0.04), (0.62, 0.5, 0.35, 1.0), mass=0.0),
            position=(TABLE_CENTER[0], TABLE_CENTER[1], TABLE_HEIGHT - 0.02),
            fixed=True,
        )
        pb.changeDynamics(table, -1, lateralFriction=0.6, physicsClientId=c)
        self.add("table", table)

    def check_drawable(self) -> None:
        """A RuntimeError where the EGL plugin would draw this client's scene wrong (see _egl_clients_made)."""
        if self.renderer == "egl" and self.scene_context != _egl_clients_made:
            raise RuntimeError("another EGL World was made since this one's scene was loaded, and PyBullet's EGL "
                               "plugin draws every client with the newest one's OpenGL context: reset() it first")

    def _load_egl(self) -> None:
        global _egl_clients_made
        # Mesa's software rasteriser loads its own LLVM, and triton (torch's compiler, loaded with transformers'
        # models) then segfaults on import, its bundled LLVM clashing with Mesa's; imported first, both work
        if importlib.util.find_spec("triton") is not None:
            import triton  # noqa: F401
        spec = importlib.util.find_spec("eglRenderer")  # the plugin pybullet's wheel ships
        with silenced_output():
            loaded = spec is not None and pb.loadPlugin(spec.origin, "_eglRendererPlugin",
                                                        physicsClientId=self.client) >= 0
            for _ in range(2 if loaded else 0):  # the images that print the vendor line
                pb.getCameraImage(1, 1, physicsClientId=self.client)
        if not loaded:
            pb.disconnect(self.client)
            self.client = None
            raise UsageError("the egl renderer does not load here (PyBullet's eglRenderer plugin found no EGL "
                             "library or driver); use --renderer tiny, PyBullet's CPU renderer")
        _egl_clients_made += 1
        _live_egl_clients.add(self.client)

    def close(self) -> None:
        if self.client is not None and pb.isConnected(self.client):
            if self.renderer != "egl":
                pb.disconnect(self.client)
            else:
                _live_egl_clients.discard(self.client)
                _closed_egl_clients.append(self.client)
                if not _live_egl_clients:
                    with silenced_output():
                        for client in _closed_egl_clients:
                            pb.disconnect(client)
                    _closed_egl_clients.clear()
        self.client = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    # ----------------------------------------------------------------- stepping
    @property
    def dt(self) -> float:
        return 1.0 / self.physics.rate_hz

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            pb.stepSimulation(physicsClientId=self.client)
            self.sim_time += self.dt
            for callback in self.step_callbacks:
                callback()

    def settle(self, steps: int | None = None) -> None:
        """Let objects come to rest after a reset or a placement."""
        self.step(self.physics.settle_steps if steps is None else steps)

    # ----------------------------------------------------------------- bodies
    def add(self, name: str, body_id: int, description: str | None = None) -> int:
        """Register a body under a unique name; `description` is how a person would call it ("red block"),
        by default the name with spaces."""
        if name in self.bodies:
            raise ValueError(f"a body named {name!r} is already in the world")
        self.bodies[name] = body_id
        self.descriptions[name] = description or name.replace("_", " ")
        return body_id

    def remove(self, name: str) -> None:
        """Take a registered body out of the simulation (a rejected placement)."""
        pb.removeBody(self.bodies.pop(name), physicsClientId=self.client)
        del self.descriptions[name]

    def scene_objects(self) -> dict[str, int]:
        """Bodies placed by the task: everything but the floor, the table and the robot."""
        return {n: b for n, b in self.bodies.items() if n not in ("floor", "table", "robot")}

    def name_of(self, body_id: int) -> str | None:
        for name, bid in self.bodies.items():
            if bid == body_id:
                return name
        return None

    def pose(self, body: int | str, link: int = -1) -> tuple[np.ndarray, np.ndarray]:
        """World position and quaternion (xyzw) of a body's base or one of its links."""
        bid = self.bodies[body] if isinstance(body, str) else body
        if link < 0:
            pos, quat = pb.getBasePositionAndOrientation(bid, physicsClientId=self.client)
        else:
            state = pb.getLinkState(bid, link, computeForwardKinematics=True, physicsClientId=self.client)
            pos, quat = state[4], state[5]
        return np.array(pos), np.array(quat)

    def com_pose(self, body: int | str, link: int = -1) -> tuple[np.ndarray, np.ndarray]:
        """Pose of the centre-of-mass frame, the frame PyBullet constraints and base resets use."""
        bid = self.bodies[body] if isinstance(body, str) else body
        if link < 0:
            return self.pose(bid)  # PyBullet's base pose is already the centre-of-mass frame
        state = pb.getLinkState(bid, link, computeForwardKinematics=True, physicsClientId=self.client)
        return np.array(state[0]), np.array(state[1])

    def joint_position(self, body: int | str, joint: int) -> float:
        bid = self.bodies[body] if isinstance(body, str) else body
        return float(pb.getJointState(bid, joint, physicsClientId=self.client)[0])

    def aabb(self, body: int | str, link: int = -1) -> tuple[np.ndarray, np.ndarray]:
        bid = self.bodies[body] if isinstance(body, str) else body
        lo, hi = pb.getAABB(bid, link, physicsClientId=self.client)
        return np.array(lo), np.array(hi)

    def in_contact(self, a: int | str, b: int | str, link_a: int | None = None, link_b: int | None = None) -> bool:
        ida = self.bodies[a] if isinstance(a, str) else a
        idb = self.bodies[b] if isinstance(b, str) else b
        kwargs = {}
        if link_a is not None:
            kwargs["linkIndexA"] = link_a
        if link_b is not None:
            kwargs["linkIndexB"] = link_b
        return len(pb.getContactPoints(ida, idb, physicsClientId=self.client, **kwargs)) > 0
