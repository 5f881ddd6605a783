# Asset library: the handle and the three head primitives.
# Sizes are SI metres. Source: the reference implementation's catalog
# (model unit 1 cm), scaled by 0.01. Face ids: 0 +Z, 1 +X, 2 +Y, 3 -X, 4 -Z, 5 -Y.
# A dock's anchor is given as an offset in the face plane: (t1, t2) in metres
# along the face's two tangent axes taken in ascending axis order
# (z-faces: x, y; x-faces: y, z; y-faces: x, z). The normal coordinate is the
# face itself. Reference docks sit at the face centre or at +-2/3 of the
# half-extent along one tangent (cube: +-0.7 cm).
version: 1
length_quantum_m: 1.0e-6      # every size is an integer multiple; keys compare exactly
material_density_kg_m3: 1240  # printed PLA, for masses computed from volume
# parts closer than this count as touching (a weld), deeper as overlapping or apart
# (the reference grammar's overlap tolerance, 1e-9): hot_core/validate.py
weld_tolerance_m: 1.0e-9
dock_patterns:
  cube_five:
    - {id: 0, anchor: [0.0, 0.0]}
    - {id: 1, anchor: [0.0, 0.007]}
    - {id: 2, anchor: [0.0, -0.007]}
    - {id: 3, anchor: [-0.007, 0.0]}
    - {id: 4, anchor: [0.007, 0.0]}
assets:
  handle:
    role: root
    shape: cylinder            # 16-sided in the reference; a true cylinder here
    axis: 1                    # local Y
    radius: 0.0045
    half_extents: [0.0045, 0.04, 0.0045]
    out_docks:
      # all five sit at the head end (y = -0.04); face 2 (+Y, the grip end) is blocked
      - {face: 0, id: 0, anchor: [0.0, -0.04]}
      - {face: 1, id: 0, anchor: [-0.04, 0.0]}
      - {face: 3, id: 0, anchor: [-0.04, 0.0]}
      - {face: 4, id: 0, anchor: [0.0, -0.04]}
      - {face: 5, id: 0, anchor: [0.0, 0.0]}
    in_docks: []
  cube:
    role: head
    shape: box
    half_extents: [0.0105, 0.0105, 0.0105]
    # five docks on each of faces 1-5: centre, then +t2, -t2, -t1, +t1 at 2/3 half-extent
    out_docks:
      - {face: 1, pattern: cube_five}
      - {face: 2, pattern: cube_five}
      - {face: 3, pattern: cube_five}
      - {face: 4, pattern: cube_five}
      - {face: 5, pattern: cube_five}
    in_docks:
      - {face: 0, id: 0, anchor: [0.0, 0.0], facings: [0]}
      - {face: 0, id: 1, anchor: [0.0, 0.007], facings: [0, 1, 2, 3]}
      - {face: 0, id: 2, anchor: [0.0, -0.007], facings: [0, 1, 2, 3]}
      - {face: 0, id: 3, anchor: [-0.007, 0.0], facings: [0, 1, 2, 3]}
      - {face: 0, id: 4, anchor: [0.007, 0.0], facings: [0, 1, 2, 3]}
  panel:
    role: head
    shape: box
    half_extents: [0.02, 0.001, 0.02]   # thin along local Y
    thin_axis: 1
    # panels connect only through their thin edges (edge ports, profile panel_edge)
    out_docks:
      - {face: 1, id: 1, anchor: [0.0, 0.0], edge: {profile: panel_edge, tangent_axis: 2}}
      - {face: 3, id: 2, anchor: [0.0, 0.0], edge: {profile: panel_edge, tangent_axis: 2}}
      - {face: 4, id: 3, anchor: [0.0, 0.0], edge: {profile: panel_edge, tangent_axis: 0}}
    in_docks:
      - {face: 0, id: 0, anchor: [0.0, 0.0], facings: [0, 1], edge: {profile: panel_edge, tangent_axis: 0}}
  small_cuboid:
    role: head
    shape: box
    half_extents: [0.003465, 0.003465, 0.007035]
    out_docks:
      - {face: 4, id: 1, anchor: [0.0, 0.0]}
    in_docks:
      - {face: 0, id: 0, anchor: [0.0, 0.0], facings: [0]}
