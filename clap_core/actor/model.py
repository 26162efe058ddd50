"""CLAP's fine-grained action predictor: the views zoomed around the planner's keypoint and the step
instruction -> the keyframe action, through encoders, RVT-2's multi-view transformer and heads.

    actor = Actor.from_pretrained("runs/actor")          # a run folder of `clap train-actor`, or its model/
    prediction = actor.predict(cloud.points, cloud.colors, keypoint, step, gripper_pose, gripper_open)
    prediction.action                                     # world frame

A checkpoint folder (`save_pretrained`): config.json (the ActorConfig, under model_type clap_actor or clap_rvt2
as the hub names a model), model.safetensors (every weight,
encoders included), and one folder per Hugging Face model with its config and tokenizer, so loading needs
neither the hub nor the original encoder folders.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_model, save_model
from torch import nn
from transformers import CLIPTextModel, Dinov2Model, SiglipModel

from ..errors import ClapError, CorruptDataError, UsageError
from ..geometry import CropZoom, ViewGeometry, Views, lift_heatmaps, project, render_views
from ..sim.action import Action
from ..config import config_dict
from ..training import from_plain, model_dir
from ..validation import check_finite_weights, check_weights_fit
from .config import ActorConfig
from .encoders import (PretrainedViewEncoder, ScratchViewEncoder, TextEncoder, load_hf, load_tokenizer, save_hf_config,
                       tiny_clip_text, tiny_dinov2, tiny_siglip)
from .heads import HeadOutput, RotationGripperHead, TranslationHead
from .mvt import MultiViewTransformer
from .rotation import bins_to_quaternion

MODEL_TYPES = {"Actor": "clap_actor", "RVT2": "clap_rvt2"}
PROPRIO_DIM = 8  # gripper open, gripper position in the views' box (normalised), gripper quaternion
VIEW_INPUTS = ("rgb", "depth", "xyz", "mask")
WEIGHTS = "model.safetensors"


def proprioception(gripper_pose: torch.Tensor, gripper_open: torch.Tensor, geometry: ViewGeometry,
                   crop: CropZoom | None = None) -> torch.Tensor:
    """(..., 7) world-frame gripper poses and (...,) open flags -> (..., 8): the position as the views see it
    (zoomed by `crop` for the fine stage) normalised to [-1, 1] over the box and clipped at +-2 (further away
    tells the heads nothing more), then the quaternion."""
    position = gripper_pose[..., :3] if crop is None else crop.apply(gripper_pose[..., :3])
    lower = torch.as_tensor(geometry.lower, dtype=position.dtype, device=position.device)
    upper = torch.as_tensor(geometry.upper, dtype=position.dtype, device=position.device)
    normalised = ((position - lower) / (upper - lower) * 2 - 1).clamp(-2, 2)
    return torch.cat([gripper_open[..., None].to(position.dtype), normalised, gripper_pose[..., 3:]], dim=-1)


def view_inputs(views: Views, device: torch.device | str) -> dict[str, torch.Tensor]:
    """One rendering as a batch of one for a stage."""
    return {name: getattr(views, name)[None].to(device) for name in VIEW_INPUTS}


def batch_views(batch: dict, prefix: str) -> dict[str, torch.Tensor]:
    """The views of a training batch: prefix "zoom" (the fine stage) or "views" (the whole scene)."""
    return {name: batch[f"{prefix}_{name}"] for name in VIEW_INPUTS}


class Stage(nn.Module):
    """Encoder + multi-view transformer + heads on one set of views; `actions=False` is RVT-2's coarse stage
    (the heatmap only)."""

    def __init__(self, encoder: nn.Module, text_dim: int, config: ActorConfig, actions: bool):
        super().__init__()
        self.geometry, nviews = config.geometry, len(config.geometry.views)
        self.encoder = encoder
        self.mvt = MultiViewTransformer(config.channels, PROPRIO_DIM, text_dim, nviews, config.grid, config.width,
                                        config.heads, config.within_layers, config.joint_layers, config.mlp_ratio)
        self.translation = TranslationHead(self.mvt.out_channels, config.patch_size)
        self.actions = RotationGripperHead(self.mvt.out_channels, nviews, config.rotation_bins) if actions else None

    def forward(self, views: dict[str, torch.Tensor], text: torch.Tensor, proprio: torch.Tensor,
                pixels: torch.Tensor | None = None, given: torch.Tensor | None = None) -> HeadOutput:
        """pixels (B, V, 2): where the rotation and gripper heads read the features (the target's in
        training); None: at the predicted point. given (B, 2): teacher-forced rotation classes of x and y."""
        tokens = self.encoder(views["rgb"], views["depth"], views["xyz"], views["mask"])
        features = self.mvt(tokens, proprio, text)
        heatmaps = self.translation(features)
        if self.actions is None:
            return HeadOutput(heatmaps)
        if pixels is None:
            pixels = project(lift_heatmaps(heatmaps.detach().float(), self.geometry)[0], self.geometry)[0]
        rotation, gripper, collision = self.actions(features, pixels.to(features.dtype), self.geometry.resolution, given)
        return HeadOutput(heatmaps, rotation, gripper, collision)


@dataclass
class ActorPrediction:
    action: Action  # world frame
    heatmaps: torch.Tensor  # (V, R, R) probabilities over each zoomed view
    views: Views  # the zoomed views the action was read from
    crop: CropZoom  # the zoom they were rendered with (its centre: the keypoint given or found)
    coarse_heatmaps: torch.Tensor | None = None  # RVT-2: stage one's probabilities over the whole-scene views
    coarse_views: Views | None = None


class _Checkpointed(nn.Module):
    """save_pretrained / from_pretrained for a model made from an ActorConfig and Hugging Face parts."""

    def __init__(self, config: ActorConfig):
        super().__init__()
        self.config = config
        self.hf_parts: dict[str, tuple] = {}  # name -> (HF config, tokenizer or None), saved in folder `name`
        self.checkpoint: Path | None = None  # the folder it was loaded from

    def save_pretrained(self, directory: Path | str) -> None:
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        for name, (hf_config, tokenizer) in self.hf_parts.items():
            save_hf_config(hf_config, directory / name)
            if tokenizer is not None:
                tokenizer.save_pretrained(directory / name)
        tmp = directory / f".{WEIGHTS}.tmp"
        save_model(self, str(tmp))
        os.replace(tmp, directory / WEIGHTS)
        tmp = directory / ".config.json.tmp"
        # model_type and architectures: what Hugging Face's hub and readers look for in a config.json to name a model
        tmp.write_text(json.dumps({"model_type": MODEL_TYPES[type(self).__name__], "architectures": [type(self).__name__],
                                   "library_name": "clap", "model": type(self).__name__,
                                   "config": config_dict(self.config)}, indent=2))
        os.replace(tmp, directory / "config.json")

    @classmethod
    def from_pretrained(cls, path: Path | str, device: str | torch.device = "cpu"):
        """A checkpoint folder, or a run folder (its model/)."""
        path = Path(path)
        folder = path if (path / WEIGHTS).is_file() else model_dir(path)
        try:
            saved = json.loads((folder / "config.json").read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise ClapError(f"{folder} holds no readable actor config.json: {e}") from None
        if saved.get("model") != cls.__name__:
            raise UsageError(f"{folder} holds a {saved.get('model')!r} checkpoint, not {cls.__name__}")
        config = from_plain(ActorConfig, saved.get("config"), str(folder / "config.json"))
        sources = {name: folder / name for name in ("siglip", "dinov2", "clip") if (folder / name).is_dir()}
        with torch.device("meta"):  # the model the config describes, laid out without memory, against the file
            check_weights_fit(folder / WEIGHTS, cls(config, sources=sources, weights=False))
        model = cls(config, sources=sources, weights=False)
        try:
            load_model(model, str(folder / WEIGHTS), device=str(device))
        except (OSError, RuntimeError, SafetensorError) as e:
            why = str(e).strip().splitlines()[0][:200] if str(e).strip() else ""
            raise CorruptDataError(f"{folder / WEIGHTS} is damaged or does not fit the model ({type(e).__name__}: {why})") from None
        check_finite_weights(model, folder / WEIGHTS)
        model.checkpoint = folder
        return model.to(device).eval()

    def describe(self) -> dict:
        """What result files record about this model: its checkpoint, the data it was trained on (from the
        run folder's config, when it came from one) and the choices that define it."""
        cfg = self.config
        models = {"siglip": cfg.siglip, "dinov2": cfg.dinov2, "inputs": cfg.inputs} if cfg.encoders == "pretrained" \
            else {"clip": cfg.clip}
        trained_on = {}
        run_config = self.checkpoint.parent / "config.json" if self.checkpoint is not None else None
        if run_config is not None and run_config.is_file():
            job = json.loads(run_config.read_text()).get("job", {})
            trained_on = {k: job.get(k) for k in ("data_dir", "val_data_dir")}
        return {"model": type(self).__name__, "checkpoint": str(self.checkpoint) if self.checkpoint else None,
                "encoders": cfg.encoders, **models, "view_size": cfg.view_size, "zoom": cfg.zoom, **trained_on}

    def _text_encoder(self, name: str, model: nn.Module, source, hf_config) -> TextEncoder:
        tokenizer = load_tokenizer(source, self.config.text_length)
        self.hf_parts[name] = (hf_config, tokenizer)
        return TextEncoder(model, tokenizer, self.config.text_length)

    def _clip(self, sources: dict, weights: bool) -> TextEncoder:
        source = sources.get("clip", self.config.clip)
        clip = load_hf(CLIPTextModel, source, weights, lambda: tiny_clip_text(self.config.text_length))
        if self.config.freeze_clip:
            clip.requires_grad_(False)
        return self._text_encoder("clip", clip, source, clip.config)

    @property
    def device(self) -> torch.device:
        return next(self.parameters()).device

    @torch.no_grad()
    def forward_stage(self, stage: str, views: dict[str, torch.Tensor], texts: list[str],
                      proprio: torch.Tensor) -> HeadOutput:
        """Stage `stage` ("fine", RVT-2's "coarse") in eval mode on a batch: views (B, V, C, R, R) by input, one
        text and one proprioception row (B, 8) per rendering; what a model server runs on stacked requests."""
        return getattr(self, stage)(views, self.text(texts), proprio)


def finish(config: ActorConfig, output: HeadOutput, views: Views, crop: CropZoom, **coarse) -> ActorPrediction:
    """The fine stage's output on one zoomed rendering -> the world-frame action."""
    geometry = config.geometry
    point, _ = lift_heatmaps(output.heatmaps.float(), geometry)
    position = crop.invert(point[0].double().cpu().numpy())
    quaternion = bins_to_quaternion(output.rotation.argmax(dim=-1))[0].cpu().numpy()
    action = Action(tuple(position), tuple(quaternion), bool(output.gripper.argmax(-1)[0]),
                    bool(output.collision.argmax(-1)[0]))
    probs = torch.softmax(output.heatmaps[0].float().flatten(-2), dim=-1).view_as(output.heatmaps[0]).cpu()
    return ActorPrediction(action, probs, views, crop, **coarse)


class Actor(_Checkpointed):
    """CLAP's actor (encoders "pretrained": SigLIP + DINOv2 + 3D position embedding, step instruction through
    SigLIP's text tower) or its "scratch" ablation (RVT-2's patchify, CLIP's text model)."""

    def __init__(self, config: ActorConfig, sources: dict[str, Path] | None = None, weights: bool = True):
        """sources: folders that replace the config's model ids (a checkpoint's own copies); weights: load the
        encoders' pretrained weights (False: their configs only, the weights come from a checkpoint)."""
        super().__init__(config)
        sources = sources or {}
        geometry = config.geometry
        if config.encoders == "pretrained":
            siglip_source, dinov2_source = sources.get("siglip", config.siglip), sources.get("dinov2", config.dinov2)
            siglip = load_hf(SiglipModel, siglip_source, weights,
                             lambda: tiny_siglip(config.text_length, config.grid * 16))
            dinov2 = None
            if config.inputs != "rgb":
                dinov2 = load_hf(Dinov2Model, dinov2_source, weights, lambda: tiny_dinov2(config.grid * 14))
                if config.freeze_dinov2:
                    dinov2.requires_grad_(False)
                dinov2.embeddings.mask_token.requires_grad_(False)  # the actor masks no patch
                self.hf_parts["dinov2"] = (dinov2.config, None)
            if config.freeze_siglip:
                siglip.requires_grad_(False)
            # the actor reads token features: the pooling heads stay as loaded
            for unused in (siglip.vision_model.head, siglip.text_model.head):
                unused.requires_grad_(False)
            self.text = self._text_encoder("siglip", siglip.text_model, siglip_source, siglip.config)
            encoder = PretrainedViewEncoder(siglip.vision_model, dinov2, config.grid, config.channels, geometry,
                                            position=config.inputs == "rgbd+pos")
        else:
            self.text = self._clip(sources, weights)
            encoder = ScratchViewEncoder(config.grid, config.channels, geometry)
        self.fine = Stage(encoder, self.text.hidden_size, config, actions=True)

    def forward(self, batch: dict) -> HeadOutput:
        """A training batch (see `clap_core.actor.training`): teacher-forced in training mode, predicted
        point and rotation chain in eval mode."""
        training = self.training
        return self.fine(batch_views(batch, "zoom"), self.text(batch["text"]), batch["zoom_proprio"],
                         batch["zoom_target_pixels"] if training else None,
                         batch["rotation_given"] if training else None)

    @torch.no_grad()
    def predict(self, points: torch.Tensor, colors: torch.Tensor, centre, instruction: str, gripper_pose,
                gripper_open: bool) -> ActorPrediction:
        """points, colors: a fused world-frame cloud (N, 3) (`geometry.fuse_observation`); centre: the
        planner's 3D keypoint; gripper_pose (7,) position + quaternion xyzw."""
        self.eval()
        return self.predict_with(self.config, self.device, self.forward_stage, points, colors, centre, instruction,
                                 gripper_pose, gripper_open)

    @staticmethod
    def predict_with(config: ActorConfig, device, forward_stage, points, colors, centre, instruction: str,
                     gripper_pose, gripper_open: bool) -> ActorPrediction:
        """`predict` with the fine stage's forward from `forward_stage` (the model's own, or a model server's)."""
        geometry = config.geometry
        crop = CropZoom.around(np.asarray(centre, dtype=np.float64), geometry, config.zoom)
        views = crop.render(torch.as_tensor(points, dtype=torch.float32, device=device),
                            torch.as_tensor(colors, device=device), geometry)
        pose = torch.as_tensor(np.asarray(gripper_pose, dtype=np.float32), device=device)[None]
        proprio = proprioception(pose, torch.tensor([bool(gripper_open)], device=device), geometry, crop)
        output = forward_stage("fine", view_inputs(views, device), [instruction], proprio)
        return finish(config, output, views, crop)


class RVT2(_Checkpointed):
    """The RVT-2 baseline: a coarse multi-view transformer on the whole-scene views finds the keypoint, a
    fine one on the views zoomed around it predicts the action; scratch encoders, both conditioned on the
    whole task description through one CLIP text model, trained from scratch."""

    def __init__(self, config: ActorConfig, sources: dict[str, Path] | None = None, weights: bool = True):
        super().__init__(config)
        if config.baseline != "rvt2":
            raise UsageError("RVT2 is built from a config with baseline: rvt2")
        self.text = self._clip(sources or {}, weights)

        def stage(actions: bool) -> Stage:
            encoder = ScratchViewEncoder(config.grid, config.channels, config.geometry)
            return Stage(encoder, self.text.hidden_size, config, actions)

        self.coarse, self.fine = stage(False), stage(True)

    def forward(self, batch: dict) -> dict[str, HeadOutput]:
        """Training: the fine stage sees the dataset's zoom (truth + noise), as RVT-2 trains it."""
        training = self.training
        text = self.text(batch["text"])
        coarse = self.coarse(batch_views(batch, "views"), text, batch["views_proprio"])
        fine = self.fine(batch_views(batch, "zoom"), text, batch["zoom_proprio"],
                         batch["zoom_target_pixels"] if training else None,
                         batch["rotation_given"] if training else None)
        return {"coarse": coarse, "fine": fine}

    @torch.no_grad()
    def predict(self, points: torch.Tensor, colors: torch.Tensor, instruction: str, gripper_pose,
                gripper_open: bool) -> ActorPrediction:
        """The coarse keypoint from the whole scene, then the fine action around it (world frame)."""
        self.eval()
        text = self.text([instruction])  # once for both stages

        def forward_stage(stage, views, _texts, proprio):
            return getattr(self, stage)(views, text, proprio)

        return self.predict_with(self.config, self.device, forward_stage, points, colors, instruction,
                                 gripper_pose, gripper_open)

    @staticmethod
    def predict_with(config: ActorConfig, device, forward_stage, points, colors, instruction: str, gripper_pose,
                     gripper_open: bool) -> ActorPrediction:
        """`predict` with the stages' forwards from `forward_stage` (the model's own, or a model server's)."""
        geometry = config.geometry
        points = torch.as_tensor(points, dtype=torch.float32, device=device)
        colors = torch.as_tensor(colors, device=device)
        pose = torch.as_tensor(np.asarray(gripper_pose, dtype=np.float32), device=device)[None]
        is_open = torch.tensor([bool(gripper_open)], device=device)
        scene = render_views(points, colors, geometry)
        coarse = forward_stage("coarse", view_inputs(scene, device), [instruction],
                               proprioception(pose, is_open, geometry))
        keypoint, _ = lift_heatmaps(coarse.heatmaps.float(), geometry)
        crop = CropZoom.around(keypoint[0].double().cpu().numpy(), geometry, config.zoom)
        views = crop.render(points, colors, geometry)
        fine = forward_stage("fine", view_inputs(views, device), [instruction],
                             proprioception(pose, is_open, geometry, crop))
        coarse_probs = torch.softmax(coarse.heatmaps[0].float().flatten(-2), -1).view_as(coarse.heatmaps[0]).cpu()
        return finish(config, fine, views, crop, coarse_heatmaps=coarse_probs, coarse_views=scene)
