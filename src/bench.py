"""Benchmarks that print the figures the issues ask for and keep them in results/bench/.

    python -m src.bench generate [data=elastic_beam] [scale=paper] [other overrides]

``generate`` makes every split of a scene in a scratch folder (the cache is never
used) and reports trajectory-steps per second.
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig, open_dict

from src import provenance
from src.atomic import write_text
from src.cli import user_errors
from src.data.store import ensure_split
from src.errors import ConfigError

CONF = provenance.ROOT / "conf"


def compose_config(name: str, overrides: list[str]) -> DictConfig:
    with initialize_config_dir(str(CONF), version_base="1.3"):
        return compose(name, overrides=overrides)


def bench_generate(overrides: list[str]) -> pd.DataFrame:
    cfg = compose_config("generate", ["data=elastic_beam", "scale=paper", *overrides])
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        with open_dict(cfg):
            cfg.paths.data_dir = scratch
        for split in cfg.data.splits:
            start = time.perf_counter()
            ensure_split(cfg.data, split, cfg.paths.data_dir)
            seconds = time.perf_counter() - start
            n = int(cfg.data.splits[split].trajectories)
            rows.append({"split": split, "trajectories": n, "seconds": seconds})
    table = pd.DataFrame(rows)
    steps = int(cfg.data.steps)
    table["steps"] = steps
    table["traj_steps_per_s"] = table.trajectories * steps / table.seconds
    total = table[["trajectories", "seconds"]].sum()
    print(f"generate {cfg.data.name} ({cfg.scale.name} scale), {steps} steps per trajectory")
    print(table.to_string(index=False, float_format=lambda v: f"{v:,.1f}"))
    rate = total.trajectories * steps / total.seconds
    print(f"total: {int(total.trajectories)} trajectories in {total.seconds:.1f} s = {rate:,.0f} trajectory-steps/s")
    return pd.DataFrame([{
        "scene": cfg.data.name,
        "scale": cfg.scale.name,
        "trajectories": int(total.trajectories),
        "steps": steps,
        "seconds": round(float(total.seconds), 2),
        "traj_steps_per_s": round(float(rate)),
        "command": "python -m src.bench generate " + " ".join(overrides),
        "commit": provenance.git_commit(),
        "machine": provenance.machine(),
        "date": provenance.now(),
    }])


BENCHES = {"generate": (bench_generate, "generate.csv")}


def record(name: str, rows: pd.DataFrame, results_dir: Path) -> Path:
    """Replace this benchmark's rows for the same scene and scale, keep the others."""
    path = results_dir / "bench" / name
    if path.exists():
        old = pd.read_csv(path)
        keep = ~old.set_index(["scene", "scale"]).index.isin(rows.set_index(["scene", "scale"]).index)
        rows = pd.concat([old[keep], rows], ignore_index=True)
    write_text(path, rows.to_csv(index=False))
    return path


@user_errors
def main(argv: list[str]) -> None:
    if not argv or argv[0] not in BENCHES:
        raise ConfigError(f"usage: python -m src.bench {{{','.join(BENCHES)}}} [overrides]; got {argv[:1]}")
    fn, filename = BENCHES[argv[0]]
    rows = fn(argv[1:])
    print(f"written to {record(filename, rows, provenance.ROOT / 'results')}")


if __name__ == "__main__":
    main(sys.argv[1:])
