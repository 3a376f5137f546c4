"""Generate (or find cached) data sets of one scene and print their summary.

    python -m src.generate data=elastic_beam scale=default [splits=[train,test]] [force=true]
"""

from __future__ import annotations

import numpy as np
from omegaconf import DictConfig

from src.common.errors import ConfigError
from src.data.store import ensure_split, load_split
from src.harness.cli import command


def split_names(cfg: DictConfig) -> list[str]:
    """``splits``: all, one split's name, or a list of names."""
    if cfg.splits == "all":
        return list(cfg.data.splits)
    return [cfg.splits] if isinstance(cfg.splits, str) else list(cfg.splits)


def summary_line(split: str, data, generated: bool) -> str:
    disp = data["displacement"]
    dynamic = np.abs(disp - disp[:, :1])  # motion away from the initial (equilibrium) state
    a = data.attrs
    dofs = list(a.get("dofs", ["x", "y", "z"][: disp.shape[-1]]))
    moves = [i for i, d in enumerate(dofs) if d != "rotation"]
    peaks = f"peak |u| {dynamic[..., moves].max():8.4f} m"
    if "rotation" in dofs:
        peaks += f"  peak |rot| {dynamic[..., dofs.index('rotation')].max():6.3f} rad"
    stepping = f" ({a['substeps']} substeps)" if isinstance(a.get("substeps"), int) else ""
    return (
        f"{split:>6}  {data.n_trajectories:5d} traj x {a['steps']:5d} steps  dt {a['dt']:g} s{stepping}  {peaks}  "
        f"{'generated' if generated else 'cached, made'} in {a['generation_seconds']:.1f} s  {data.path}"
    )


@command("generate")
def main(cfg: DictConfig) -> None:
    if not isinstance(cfg.force, bool):
        raise ConfigError(f"force={cfg.force!r} must be true or false")
    print(f"{cfg.data.name} ({cfg.scale.name} scale)")
    for split in split_names(cfg):
        status = ensure_split(cfg.data, split, cfg.paths.data_dir, force=cfg.force)
        print(summary_line(split, load_split(cfg.data, split, cfg.paths.data_dir), status.generated))


if __name__ == "__main__":
    main()
