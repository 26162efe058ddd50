"""Policies by name, for the command line."""

from __future__ import annotations

from ..errors import ClapError, UsageError
from ..provenance import recorded_path
from ..training import read_config
from .base import Policy

ORACLE = "oracle"

POLICIES = ("expert", "clap", "rvt2")
# the run folders each policy is built from (the `clap evaluate` / `rollout` options of the same names)
POLICY_OPTIONS = {"expert": (), "clap": ("planner", "actor"), "rvt2": ("checkpoint",)}


def check_policy_options(name: str, options: dict) -> dict:
    """The options that are set, checked against what `name` takes; run folders must exist."""
    if name not in POLICIES:
        raise UsageError(f"unknown policy {name!r}; available: {', '.join(POLICIES)}")
    given = {k: v for k, v in options.items() if v is not None}
    missing = [f"--{k}" for k in POLICY_OPTIONS[name] if k not in given]
    extra = [f"--{k}" for k in given if k not in POLICY_OPTIONS[name]]
    if missing:
        raise UsageError(f"--policy {name} needs {' and '.join(missing)}")
    if extra:
        raise UsageError(f"{', '.join(extra)} do not apply to --policy {name}")
    for key, value in given.items():
        if value != ORACLE:
            read_config(value)  # a clear error for a folder that is not a training run
    if name == "clap" and given["planner"] == ORACLE and given["actor"] == ORACLE:
        raise UsageError("at most one of --planner and --actor can be oracle (both is --policy expert)")
    if name == "rvt2" and given["checkpoint"] == ORACLE:
        raise UsageError("--checkpoint is a run folder of `clap train-actor --baseline rvt2`")
    return given


def describe_policy(name: str, options: dict) -> dict:
    """What result files record: each run folder, the data it was trained on, the levels its language
    plans and object scenes covered and, for a planner, the variations and object names it was shown to
    ground (from the run's config.json; models are not loaded)."""
    described = {}
    for key, value in check_policy_options(name, options).items():
        if value == ORACLE:
            described[key] = ORACLE
            continue
        run = read_config(value)
        job = run.get("job", {})
        planner = job.get("planner", {})
        described[key] = {"run": recorded_path(value), "kind": run.get("kind"), "data_dir": job.get("data_dir"),
                          "val_data_dir": job.get("val_data_dir"),
                          **({"grounding_vocabulary": job["grounding_vocabulary"]} if "grounding_vocabulary" in job else {}),
                          **{k: planner[k] for k in ("model", "plan_levels", "object_levels") if k in planner},
                          **{k: job[k] for k in ("encoders", "baseline", "siglip", "dinov2") if k in job},
                          "optim": run.get("optim")}
    return described


# what a policy's cameras are when its training data cannot be read (the expert, an oracle half, data elsewhere)
DEFAULT_CAMERAS = {"image_size": 256, "renderer": "tiny"}
CAMERA_WORDS = {"image_size": "{} px cameras", "renderer": "images of the {} renderer"}


def trained_cameras(name: str, options: dict) -> dict[str, tuple[dict, str]]:
    """For each run folder of the policy: (the camera settings of the dataset it was trained on, as
    clap_core.data.dataset.camera_settings gives them, that dataset), where the dataset's meta.json can still be
    read (from the run's config.json; nothing loaded)."""
    from ..data.dataset import Dataset, camera_settings

    trained = {}
    for key, value in check_policy_options(name, options).items():
        data_dir = read_config(value).get("job", {}).get("data_dir") if value != ORACLE else None
        if data_dir is None:
            continue
        try:
            configs = Dataset(data_dir).meta()["configs"]
        except (ClapError, OSError):
            continue  # the data is not on this machine: its cameras cannot be checked
        trained[key] = (camera_settings(configs.get("episodes", next(iter(configs.values()), {}))), data_dir)
    return trained


def policy_cameras(name: str, options: dict, requested: dict) -> dict:
    """The camera settings (image_size, renderer; `requested`: each asked for, or None) to run the policy with:
    its models' training data's (DEFAULT_CAMERAS' when unknown) where none is asked for; another than the models
    were trained on is refused, not run silently (a renderer's pixels differ from the other's as much as another
    size's). The training data's meta.json are read once for both."""
    trained = trained_cameras(name, options)
    return {setting: _camera_setting(options, setting, wanted, trained) for setting, wanted in requested.items()}


def _camera_setting(options: dict, setting: str, requested, cameras_by_run: dict):
    trained = {key: (cameras[setting], data_dir) for key, (cameras, data_dir) in cameras_by_run.items()}
    words, flag = CAMERA_WORDS[setting], f"--{setting.replace('_', '-')}"
    if len({value for value, _ in trained.values()}) > 1:
        raise UsageError("the policy's models were trained on different cameras ("
                         + ", ".join(f"--{k} on {d}: {words.format(v)}" for k, (v, d) in trained.items()) + ")")
    if not trained:
        return DEFAULT_CAMERAS[setting] if requested is None else requested
    key, (value, data_dir) = next(iter(trained.items()))
    if requested is not None and requested != value:
        raise UsageError(f"{flag} {requested}: the --{key} run {options[key]} was trained on {words.format(value)} "
                         f"({data_dir}); evaluate it with {flag} {value} (or leave the option out)")
    return value


def served_options(name: str, options: dict) -> list[str]:
    """The options of `name` that name a learned model (the run folders, oracle halves not): what a model server
    holds; empty for the expert."""
    return [key for key, value in check_policy_options(name, options).items() if value != ORACLE]


def load_models(name: str, device: str = "cpu", decoding: str = "grammar", **options) -> dict:
    """The learned models of policy `name` by option: a Planner ("planner"), an Actor ("actor"), an RVT2
    ("checkpoint"); oracle halves have none."""
    from ..actor import RVT2, Actor
    from ..planner import Planner

    given = check_policy_options(name, options)
    loaders = {"planner": lambda path: Planner.from_pretrained(path, device=device, decoding=decoding),
               "actor": lambda path: Actor.from_pretrained(path, device=device),
               "checkpoint": lambda path: RVT2.from_pretrained(path, device=device)}
    return {key: loaders[key](given[key]) for key in served_options(name, options)}


def make_policy(name: str, device: str = "cpu", decoding: str = "grammar", models: dict | None = None,
                **options) -> Policy:
    """options: planner, actor (run folders or "oracle") for clap; checkpoint (a run folder) for rvt2.
    decoding: the clap planner's (grammar | free). models: the learned models by option, as `load_models`
    gives them (or a model server's clients, clap_core.policy.model_server); None: loaded here."""
    given = check_policy_options(name, options)
    if name == "expert":
        from .expert import ExpertPolicy
        return ExpertPolicy()
    if models is None:
        models = load_models(name, device=device, decoding=decoding, **given)
    from .clap import ClapPolicy, Rvt2Policy
    if name == "clap":
        return ClapPolicy(models.get("planner"), models.get("actor"))
    return Rvt2Policy(models["checkpoint"])
