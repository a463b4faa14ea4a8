"""``orbsfm synth all``: render everything a config's ``synthetic`` section asks for (by hand)."""

from __future__ import annotations

from pathlib import Path

from orbsfm.cli.arguments import progress_bar
from orbsfm.synth import layouts, rig
from orbsfm.synth.effects import Effects


def render_config(config_path: str, quiet: bool = False) -> None:
    """Everything the config's ``synthetic`` section describes (for use by hand)."""
    from orbsfm.config import load_yaml, validate_config
    from orbsfm.errors import ConfigError

    cfg = load_yaml(config_path)
    validate_config(cfg, source=config_path)
    syn = cfg.get("synthetic")
    if not syn:
        raise ConfigError(f"{config_path}: has no `synthetic` section")
    root, seed, size = Path(syn["root"]), syn["seed"], tuple(syn["native_size"])
    effects = Effects.from_mapping(syn.get("effects"))
    raw = syn["kitti_raw"]
    layouts.write_kitti_raw_calib(root / "kitti_raw" / raw["date"], size)
    for d in raw["drives"]:
        name = f"{raw['date']}_drive_{d}"
        drive = layouts.make_drive(rig.derived_seed(seed, "kitti_raw", name), raw["frames"], effects=effects)
        with progress_bar(raw["frames"] * 2, f"synth {name}", quiet) as bar:
            layouts.write_kitti_raw_drive(root / "kitti_raw" / raw["date"] / f"{name}_sync", drive, size,
                                          progress=bar.update)
    odo = syn["kitti_odometry"]
    for s in odo["sequences"]:
        drive = layouts.make_drive(rig.derived_seed(seed, "kitti_odometry", s), odo["frames"], effects=effects)
        with progress_bar(odo["frames"], f"synth odometry {s}", quiet) as bar:
            layouts.write_kitti_odometry(root / "kitti_odometry", s, drive, size, progress=bar.update)
    vk = syn["vkitti2"]
    for s in vk["scenes"]:
        drive = layouts.make_drive(rig.derived_seed(seed, "vkitti2", s), vk["frames"], stops=False, effects=effects)
        with progress_bar(vk["frames"], f"synth Scene{s}", quiet) as bar:
            layouts.write_vkitti2_scene(root / "vkitti2" / f"Scene{s}", drive, vk["conditions"], size, bar.update)
