"""How every entry point composes its config (``python -m src.run``, ``src.generate``,
``src.bench``, ``src.cost``, ``src.stability``, and the tests): the resolvers the
configs use, the top-level ``sweeps/`` folder as the ``sweeps`` group, and the check
that a composed config is one scene's. Importing this module registers the resolvers
and the sweeps (as Hydra registers its own), so a config composes the same way
wherever it is composed: in a command, in a test, or in a job a launcher started in a
process of its own.
"""

from __future__ import annotations

from typing import Any

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from src.common import provenance
from src.common.errors import ConfigError
from src.common.progress import interactive

CONF = provenance.ROOT / "conf"
SWEEPS = provenance.ROOT / "sweeps"
CONFIG_ERRORS = (HydraException, OmegaConfBaseException)  # unknown option or key, bad override syntax


def model_setting(key: str, *, _root_: DictConfig) -> Any:
    """``key`` (dotted) of ``model.settings`` for this run's scene and scale. The table's
    entries are read from the most general to the most specific, each overriding the one
    before: ``all``, ``all@<scale>``, ``<data.scene>``, ``<data.scene>@<scale>``,
    ``<data.name>``, ``<data.name>@<scale>``. A value set on the command line
    (``model.window=100``) replaces the lookup altogether."""
    table = _root_.model.get("settings") or {}
    scene, name, scale = _root_.data.scene, _root_.data.name, _root_.scale.name
    entries = ["all", f"all@{scale}", scene, f"{scene}@{scale}", name, f"{name}@{scale}"]
    found = None
    for entry in entries:
        value = OmegaConf.select(table[entry], key, default=None) if entry in table else None
        if value is not None:
            found = value
    if found is None:
        raise ConfigError(
            f"model={_root_.model.name} sets no {key} for data={name} (model.settings has none of {', '.join(entries)})"
        )
    return found


def user_groups(*groups: str) -> str:
    """The options of the groups a user chooses, one line each, for ``--help``."""
    lines = []
    for group in groups:
        folder = SWEEPS if group == "sweeps" else CONF / group
        lines.append(f"{group}: {', '.join(sorted(p.stem for p in folder.glob('*.yaml')))}")
    return "\n".join(lines)


def training_steps(steps: int, *, _root_: DictConfig) -> int:
    """``steps`` at the model's ``budget`` (``model.budget``, 1 where a model has none): the
    trainer's steps are the scale's ``train.max_steps`` times it (a model whose iterations
    cost less gets more of them in the same wall time, and a sweep over ``train.max_steps``
    scales every model's), and so are the steps between validations, so that every model
    validates as many times per run."""
    return max(1, round(int(steps) * float(OmegaConf.select(_root_, "model.budget", default=1))))


def run_folder(*, _root_: DictConfig) -> str:
    from src.harness.run_folder import run_dir  # here: the run folder's rules import the data and hashing code

    return str(run_dir(_root_))


def register() -> None:
    """What composing a config needs (idempotent): the resolvers, and every
    ``sweeps/*.yaml`` as an option of the ``sweeps`` group (a study's config: ``@package
    _global_``, a multirun). Hydra passes the config store on to the processes its
    launchers start, so joblib and SLURM jobs see the sweeps too."""
    for name, fn in {
        "setting": model_setting,
        "training_steps": training_steps,
        "groups": user_groups,
        "interactive": interactive,
        "run_dir": run_folder,
    }.items():
        OmegaConf.register_new_resolver(name, fn, replace=True)
    store = ConfigStore.instance()
    for path in sorted(SWEEPS.glob("*.yaml")):
        store.store(group="sweeps", name=path.stem, node=OmegaConf.load(path), package="_global_")


def check_composition(cfg: DictConfig) -> None:
    """A config mixes no two scenes: the sizes (``conf/scale/<scene>/<scale>.yaml``) are
    the chosen scene's. They are no group a user chooses, but ``+scale/<scene>=...``
    could still append another scene's."""
    sizes = OmegaConf.select(cfg, "scale.sizes_of", default=None)
    name = OmegaConf.select(cfg, "data.name", default=None)
    if sizes is not None and name is not None and sizes != name:
        raise ConfigError(f"the sizes of data={sizes} are mixed into data={name}; choose the scene with data= only")


def one_line(exc: BaseException) -> str:
    """A Hydra or OmegaConf error's message, with the OmegaConf error it wraps (which names
    the key), in one line and without the config search path Hydra appends."""
    parts = [str(exc)]
    if isinstance(exc.__cause__, OmegaConfBaseException):
        parts.append(str(exc.__cause__))
    return " ".join(" ".join(parts).split("Config search path")[0].split())


def without_keys(tree: dict[str, Any], dotted: tuple[str, ...]) -> dict[str, Any]:
    """``tree`` (a plain config) with the ``a.b.c`` keys removed, where they exist."""
    for path in dotted:
        *parents, key = path.split(".")
        node = tree
        for parent in parents:
            node = node.get(parent) or {}
        node.pop(key, None)
    return tree


def compose(name: str, overrides: list[str] | None = None, return_hydra_config: bool = False) -> DictConfig:
    """``conf/<name>.yaml`` with ``overrides``, as its command composes it; an unknown
    option or key is a one-line ConfigError."""
    with initialize_config_dir(str(CONF), version_base="1.3"):
        try:
            cfg = hydra_compose(name, overrides=overrides or [], return_hydra_config=return_hydra_config)
        except CONFIG_ERRORS as exc:
            raise ConfigError(one_line(exc)) from None
    check_composition(cfg)
    return cfg


register()
