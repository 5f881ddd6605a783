"""`hot export DESIGN --stl FILE [--obj FILE] [--mjcf FILE]`: printable meshes of a tool.

STL and OBJ are written in millimetres (what slicers expect); the MJCF is in
metres, one body holding the handle and a mesh geom per deformed part. An existing file is
not written over without --force.

Exit status: 0 written, 1 the tool makes no printable solid (its parts not one piece, a
mesh that is not closed), 2 a bad argument, an existing output, a missing or malformed Design."""
import json
import sys

from hot_core.arguments import DESIGN_HELP, add_force, design_argument, writable


def register(sub):
    p = sub.add_parser("export", help="write a design's tool as STL/OBJ (millimetres) and MJCF")
    p.add_argument("design", help=DESIGN_HELP)
    p.add_argument("--stl", metavar="FILE", help="one watertight solid, binary STL, millimetres")
    p.add_argument("--obj", metavar="FILE", help="the same solid as OBJ, millimetres")
    p.add_argument("--mjcf", metavar="FILE", help="MJCF of the tool alone (metres), checked by MuJoCo's compiler")
    add_force(p)
    p.add_argument("--json", action="store_true", help="print what was measured as one JSON object")
    p.set_defaults(func=run)


def run(args):
    from hot_core.cage import ShapeError
    from hot_core.shape.export import as_shape, export_mjcf, export_obj, export_stl

    if not (args.stl or args.obj or args.mjcf):
        print("hot export: error: give at least one of --stl, --obj, --mjcf", file=sys.stderr)
        return 2
    paths = [(flag, getattr(args, flag)) for flag in ("stl", "obj", "mjcf") if getattr(args, flag)]
    if len({p for _, p in paths}) < len(paths):
        raise ValueError("--stl, --obj and --mjcf must name different files")
    design = design_argument(args.design)
    for flag, path in paths:
        writable(path, args.force, f"--{flag}")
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
    except ShapeError as exc:   # what was asked, a printable solid, was not achieved
        print(f"hot export: {args.design}: {exc}", file=sys.stderr)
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
