# Stage 2: cage deformation of head primitives, validity filters, refinement
# schedule and mesh export. SI units (metres) unless a key says otherwise.
# "normalized" means divided by the primitive's longest full side (its
# reference length), as the reference implementation does.
version: 1

validity:
  # Largest displacement of any cage corner, normalized (the reference implementation's bound).
  max_normalized_displacement: 0.125
  # Planarity of connected faces: distance of a corner from the plane of the
  # other three, normalized (reference constraint tolerance 1e-8).
  planarity_tolerance: 1.0e-8
  # Degeneracy, normalized units (reference: edge > 1e-5, face area > 1e-8).
  min_edge: 1.0e-5
  min_face_area: 1.0e-8
  # Hexahedron volume over its rest volume; below this the part is a sliver.
  min_volume_ratio: 1.0e-3
  # Trilinear Jacobian determinant over the rest determinant at the 8 corners
  # and the centre; the reference asks > 1e-8 at its sample points.
  min_jacobian_ratio: 1.0e-8
  # Separating-axis tests: two parts (or a part and a scene box) penetrate
  # when they overlap by more than this along every axis. Reference margin
  # 1e-4 model units (1 cm) = 1e-6 m. Touching face to face stays legal.
  penetration_margin_m: 1.0e-6
  # A child's attach face must keep at least this fraction of its rest
  # contact area on its parent's deformed face, else it is disconnected.
  min_contact_ratio: 0.5
  # Alternating projections that make connected faces planar again.
  planarity_sweeps: 60

refine:
  # Acceptance: success and loss <= stage1 + epsilon * max(1, |stage1|) (paper: 2 %).
  epsilon: 0.02
  # Perturbation magnitude is the RMS normalized displacement of the free
  # corners (the DR of a step, as a fraction). The reference's shells run
  # 0.01 .. 0.10 with a cap of 0.125.
  initial_step: 0.01
  grow: 1.5
  shrink: 0.5
  max_step: 0.1
  min_step: 0.0005
  # Rollouts (each one re-optimizes the action) per refinement.
  max_rollouts: 40
  # Try the opposite direction before shrinking: for a smooth loss one of
  # +d and -d descends to first order.
  try_opposite: true

export:
  # The handle is a true cylinder in the design; the mesh uses this many sides.
  # Volume deficit of an n-gon: 1 - sin(2 pi/n) n / (2 pi); 0.16 % at 64.
  handle_segments: 64
  # Parts that touch face to face are fused by pushing each attach face this
  # far into its parent, so rounding never leaves a zero-thickness seam.
  # Adds contact_area x 1e-6 m to the volume (under 0.01 % for the library).
  fuse_overlap_m: 1.0e-6
  # A box on the handle's side touches the cylinder only along a line, which
  # would print as a hairline joint: fill the gap between the cylinder and the
  # box face over the box's footprint (inside the handle's bounding box).
  handle_side_pad: true
  # Printers read STL/OBJ in millimetres.
  mesh_unit_scale: 1000.0
