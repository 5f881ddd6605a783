"""`hot export DESIGN --stl FILE [--obj FILE] [--mjcf FILE]`: printable meshes of a tool.

STL and OBJ are written in millimetres (what slicers expect); the MJCF is in
metres, one body holding the handle and a mesh geom per deformed part."""
import json
import sys


def register(sub):
    p = sub.add_parser("export", help="write a design's tool as STL/OBJ (millimetres) and MJCF")
    p.add_argument("design", help="a Design JSON file, or a task name for its reference tool")
    p.add_argument("--stl", metavar="FILE", help="one watertight solid, binary STL, millimetres")
    p.add_argument("--obj", metavar="FILE", help="the same solid as OBJ, millimetres")
    p.add_argument("--mjcf", metavar="FILE", help="MJCF of the tool alone (metres), checked by MuJoCo's compiler")
    p.add_argument("--json", action="store_true", help="print what was measured as one JSON object")
    p.set_defaults(func=run)


def run(args):
    from hot_core.cage import ShapeError
    from hot_core.shape.export import as_shape, export_mjcf, export_obj, export_stl
    from hot_core.shape.io import load_design

    if not (args.stl or args.obj or args.mjcf):
        print("hot export: give at least one of --stl, --obj, --mjcf", file=sys.stderr)
        return 2
    design = load_design(args.design)
    try:
        shape = as_shape(design)
        out = {"design": args.design, "dr_percent": shape.dr_percent()}
        if args.stl:
            out["stl"] = export_stl(shape, args.stl).as_dict()
        if args.obj:
            out["obj"] = export_obj(shape, args.obj).as_dict()
        if args.mjcf:
            export_mjcf(shape, args.mjcf)
            out["mjcf"] = {"path": args.mjcf, "compiles": True}
    except ShapeError as exc:
        print(f"hot export: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(out))
        return 0
    for kind in ("stl", "obj"):
        r = out.get(kind)
        if r:
            print(f"{kind.upper()} {r['path']}: {r['triangles']} triangles, volume {r['volume']:.1f} mm^3 "
                  f"(union of parts {r['reference_volume']:.1f}, side pads {r['pad_volume']:.1f}; "
                  f"{100 * r['volume_error']:.2f} % off), watertight {r['watertight']}, "
                  f"consistent normals {r['winding_consistent']}, solids {r['bodies']}")
    if "mjcf" in out:
        print(f"MJCF {args.mjcf}: compiles in MuJoCo")
    return 0
