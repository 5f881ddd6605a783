"""Stage 2 shape layer: cage deformation of head primitives, validity filters,
deformation ratio, the shape-action refinement loop and printable exports."""
from hot_core.shape.cage import Cage, ShapeError, ToolShape, build_cages, convex_mesh

__all__ = ["Cage", "ShapeError", "ToolShape", "build_cages", "convex_mesh"]
