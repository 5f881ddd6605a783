"""Stage 2 shape layer: cage deformation of head primitives, validity filters,
deformation ratio, the shape-action refinement loop and printable exports.

Entry points other code calls:
  ToolShape(geometry, offsets) / ToolShape.from_dict(geometry, design.shape)
      corners(body), hull(body), volumes(), masses(density), marker(label),
      dr_percent(), dr_per_primitive(), projected(), to_dict()
  validity.check_shape(shape, scene_boxes, poses) -> [Violation]
  refine.refine(shape0, action0, rollout, stage1_loss=..., seed=...) -> RefineResult
  simulate.task_rollout(task, geometry) -> rollout;  simulate.refine_design(design)
  export.export_stl / export_obj / export_mjcf / tool_mjcf / primitive_meshes
"""
from hot_core.cage import Cage, ShapeError, ToolShape, build_cages, convex_mesh

__all__ = ["Cage", "ShapeError", "ToolShape", "build_cages", "convex_mesh"]
