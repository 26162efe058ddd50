"""The actor's configuration: model, data and (nested) optimiser settings, one YAML file per preset
(examples/configs/actor-cpu.yaml, actor-paper.yaml; rvt2-cpu.yaml, rvt2-paper.yaml for the baseline)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..data.trajectories import TrajectoryConfig
from ..geometry import AugmentConfig, ViewGeometry
from ..training import OptimConfig
from .encoders import TINY

ENCODERS = ("pretrained", "scratch")
# the pretrained encoders' inputs (the paper's appendix ablation): RGB (SigLIP) only, + depth (DINOv2), + the 3D
# position embedding of each patch's xyz (CLAP's)
INPUTS = ("rgb", "rgbd", "rgbd+pos")
BASELINES = (None, "rvt2")
# what the model's sizes may be: far past the paper's (RVT-2: 64 channels, width 512, 8 heads, 4 + 4 layers, 224 px
# views) and short of a model that would fill memory or take minutes to build, from a YAML file or a checkpoint's
SIZES = {"view_size": (16, 1024), "patch_size": (1, 256), "text_length": (1, 1024), "channels": (1, 1024),
         "width": (1, 4096), "heads": (1, 128), "within_layers": (0, 64), "joint_layers": (0, 64)}
MAX_MLP_RATIO = 16


@dataclass(frozen=True)
class ActorConfig:
    # encoders: CLAP's pretrained SigLIP + DINOv2, or RVT-2's patchify of the raw channels (with CLIP's text
    # model for the language); each model an HF id, a local folder, or "tiny"
    encoders: str = "pretrained"
    siglip: str = TINY
    dinov2: str = TINY
    clip: str = TINY
    inputs: str = "rgbd+pos"  # one of INPUTS, for the pretrained encoders (RVT-2's patchify takes every channel)
    freeze_siglip: bool = False  # SigLIP's vision and text towers
    freeze_dinov2: bool = False
    freeze_clip: bool = False
    baseline: str | None = None  # None: CLAP's actor on the zoomed views; "rvt2": RVT-2's coarse + fine stages
    # views and tokens
    view_size: int = 112  # px per view side
    patch_size: int = 16  # token grid = view_size / patch_size per side
    zoom: float = 4.0
    text_length: int = 64  # tokens, padded
    # multi-view transformer (RVT-2: channels 64, width 512, 8 heads, 4 + 4 layers)
    channels: int = 32
    width: int = 128
    heads: int = 4
    within_layers: int = 2
    joint_layers: int = 2
    mlp_ratio: float = 4.0
    rotation_bins: int = 72
    heatmap_sigma: float = 1.5  # px
    rotation_jitter: tuple[int, int] = (-2, 1)  # bins added to the teacher-forced classes, inclusive
    # data
    followups: int = 5
    centre_noise: float = 0.05  # m, uniform per axis, on the zoom centre
    augment: bool = True  # SE(3): translation and yaw
    max_translation: float = 0.125  # m per axis
    max_yaw_deg: float = 45.0
    cache: str | None = None  # folder for the view cache; needs draws_per_sample when noise or augmentation is on
    draws_per_sample: int | None = None
    val_fraction: float = 0.1  # episodes held out when no validation folder is given
    data_seed: int = 0
    optim: OptimConfig = field(default_factory=OptimConfig)

    def __post_init__(self):
        problems = [f"{name} must lie in {low}..{high}, got {getattr(self, name)}"
                    for name, (low, high) in SIZES.items() if not low <= getattr(self, name) <= high]
        if not 0 < self.mlp_ratio <= MAX_MLP_RATIO:
            problems.append(f"mlp_ratio must lie in (0, {MAX_MLP_RATIO}], got {self.mlp_ratio}")
        if problems:  # the checks below divide by these
            raise ValueError("; ".join(problems))
        if self.encoders not in ENCODERS:
            problems.append(f"encoders must be one of {', '.join(ENCODERS)}, got {self.encoders!r}")
        if self.inputs not in INPUTS:
            problems.append(f"inputs must be one of {', '.join(INPUTS)}, got {self.inputs!r}")
        elif self.inputs != "rgbd+pos" and self.encoders != "pretrained":
            problems.append(f"inputs {self.inputs} ablates the pretrained encoders' inputs; the scratch encoders "
                            "(RVT-2's patchify) take every channel")
        if self.baseline not in BASELINES:
            problems.append(f"baseline must be rvt2 or null, got {self.baseline!r}")
        if self.baseline == "rvt2" and self.encoders != "scratch":
            problems.append("the rvt2 baseline uses scratch encoders (set encoders: scratch)")
        if self.patch_size < 1 or self.view_size % self.patch_size:
            problems.append(f"view_size ({self.view_size}) must be a multiple of patch_size ({self.patch_size})")
        if not self.zoom >= 1:
            problems.append(f"zoom must be at least 1, got {self.zoom}")
        if self.rotation_bins < 2 or 360 % self.rotation_bins:
            problems.append(f"rotation_bins must divide 360, got {self.rotation_bins}")
        if self.rotation_jitter[0] > 0 or self.rotation_jitter[1] < 0:
            problems.append(f"rotation_jitter is (low <= 0, high >= 0), got {self.rotation_jitter}")
        if self.width % self.heads:
            problems.append(f"width ({self.width}) must be a multiple of heads ({self.heads})")
        if not 0 <= self.val_fraction < 1:
            problems.append(f"val_fraction must lie in [0, 1), got {self.val_fraction}")
        if problems:
            raise ValueError("; ".join(problems))

    @property
    def grid(self) -> int:
        return self.view_size // self.patch_size

    @property
    def geometry(self) -> ViewGeometry:
        return ViewGeometry(resolution=self.view_size)

    @property
    def language(self) -> str:
        """The sample field the actor is conditioned on: CLAP's step instruction, RVT-2's task description."""
        return "instruction" if self.baseline == "rvt2" else "step"

    def trajectory_config(self) -> TrajectoryConfig:
        augment = AugmentConfig(max_translation=(self.max_translation,) * 3, max_yaw_deg=self.max_yaw_deg) \
            if self.augment else None
        return TrajectoryConfig(followups=self.followups, zoom=self.zoom, centre_noise=self.centre_noise,
                                augment=augment, geometry=self.geometry, seed=self.data_seed,
                                draws_per_sample=self.draws_per_sample)
