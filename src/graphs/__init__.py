"""Graph representations per scene kind (``data.scene``)."""

from __future__ import annotations

from src.common.schema import one_of
from src.data.h5 import TrajectorySet
from src.graphs import beam, mesh

GRAPHS = {"beam": beam, "plate": mesh, "cloth": mesh, "flag_simple": mesh}


def graph_module(scene: str):
    """The module declaring a scene's feature names and sizes and its graph class."""
    return GRAPHS[one_of(scene, GRAPHS, "data.scene")]


def graph_from_split(scene: str, data: TrajectorySet):
    return graph_module(scene).from_split(data)
