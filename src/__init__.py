"""Benchmark harness for learned simulators of deformable bodies."""

import os
from pathlib import Path

# Configs root their paths at the repository (conf/paths/default.yaml).
os.environ.setdefault("PROJECT_ROOT", str(Path(__file__).resolve().parents[1]))
