"""The fields every triangle-mesh scene writes (plate, cloth, FLAGSIMPLE): the mesh that
``src/graphs/mesh.py`` builds its graph from and the node kinematics the models learn."""

from __future__ import annotations

from src.data.h5 import Schema

MESH_SCHEMA: Schema = {
    "reference_position": (("node", 3), "float64"),
    "mesh_pos": (("node", 2), "float64"),
    "cells": (("cell", 3), "int64", "index:node"),
    "node_type": (("node",), "int64"),
    "boundary": (("node", 3), "uint8", "flag"),
    "mass": (("node", 3), "float64"),
    "displacement": (("trajectory", "time", "node", 3), "float64"),
    "velocity": (("trajectory", "time", "node", 3), "float32"),
    "acceleration": (("trajectory", "time", "node", 3), "float32"),
}
