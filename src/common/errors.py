"""Errors the harness reports to users as one line naming the culprit."""


class HarnessError(Exception):
    """Base class: entry points print the message and exit with status 2."""


class ConfigError(HarnessError):
    """A config key has an impossible or unknown value."""


class UndefinedCombination(ConfigError):
    """A model / ablation / scene combination the paper does not define; a multirun
    over a grid skips it and marks its folder."""


class DataError(HarnessError):
    """A data file is missing, corrupt or does not match its config."""


class SolverError(HarnessError):
    """A physics solver was asked to do something it cannot do stably."""


class TrainingError(HarnessError):
    """Training cannot go on without producing a wrong model (e.g. a NaN loss)."""


class OutputError(HarnessError):
    """A result could not be written (disk full, no permission); earlier files are intact."""
