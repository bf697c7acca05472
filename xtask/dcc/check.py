"""DCC check for hairgen grooms (run by `cargo xtask dcc-check`, inside its venv).

Checks, for one fixture groom written as .usda and .abc by hairgen:
  1. Pixar USD (usd-core) opens the .usda and finds the expected curve count, point count, widths
     and colours (primvars:displayColor, vertex interpolation);
  2. Blender (bpy) imports the .usda and the .abc and finds the same curves: counts, a few
     point positions within the tolerance (world space, after Blender's Y-up -> Z-up conversion),
     widths, and the .usda's colours (the displayColor attribute);
  3. Blender renders a small Cycles (CPU) picture of the imported .abc groom.

Usage: python check.py EXPECTED.json OUT.png
EXPECTED.json (written by xtask): {"usda": path, "abc": path, "abc_units_per_metre": 100.0,
  "curves": C, "points": P, "vertex_counts": [...], "probe_points": {"index": [x, y, z] (metres, +Y up)},
  "widths": [...] (metres, per point), "colors": [[r, g, b], ...] (linear, per point) or null,
  "tolerance": 1e-5}
Prints one "CHECK <name>: ok|FAIL ..." line per check and exits non-zero on any failure.
"""

import json
import math
import sys
import time

failures = []


def check(name, ok, detail=""):
    print(f"CHECK {name}: {'ok' if ok else 'FAIL'} {detail}".rstrip(), flush=True)
    if not ok:
        failures.append(name)


def yup_to_blender(p):
    # Blender converts Alembic/USD Y-up files to its Z-up frame: (x, y, z) -> (x, -z, y).
    return (p[0], -p[2], p[1])


def main():
    exp = json.load(open(sys.argv[1]))
    out_png = sys.argv[2]
    tol = exp["tolerance"]
    probes = {int(k): v for k, v in exp["probe_points"].items()}

    # ---------------------------------------------------------------- 1. Pixar USD
    t0 = time.time()
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(exp["usda"])
    check("usd.open", stage is not None)
    mpu = UsdGeom.GetStageMetersPerUnit(stage)
    up = UsdGeom.GetStageUpAxis(stage)
    prims = [p for p in stage.Traverse() if p.IsA(UsdGeom.BasisCurves)]
    check("usd.basiscurves_prims", len(prims) >= 1, f"found {len(prims)}")
    counts, points, widths = [], [], []
    for p in prims:
        c = UsdGeom.BasisCurves(p)
        counts += list(c.GetCurveVertexCountsAttr().Get())
        points += [tuple(v) for v in c.GetPointsAttr().Get()]
        w = c.GetWidthsAttr().Get()
        w = list(w) if w is not None else []
        # A groom of one width is written with constant interpolation (one value): expand it.
        if c.GetWidthsInterpolation() == UsdGeom.Tokens.constant and len(w) == 1:
            w = w * len(c.GetPointsAttr().Get())
        widths += w
    check("usd.curve_count", len(counts) == exp["curves"], f"{len(counts)} vs {exp['curves']}")
    check("usd.point_count", len(points) == exp["points"], f"{len(points)} vs {exp['points']}")
    check("usd.vertex_counts", counts == exp["vertex_counts"])
    check("usd.up_axis", up == "Y", f"upAxis={up} metersPerUnit={mpu}")
    if len(widths) == exp["points"]:
        err = max(abs(w * mpu - e) for w, e in zip(widths, exp["widths"]))
        check("usd.widths", err <= tol, f"max |width - expected| = {err:.3g} m")
    else:
        check("usd.widths", False, f"{len(widths)} widths for {exp['points']} points")
    if len(points) == exp["points"]:
        err = max(math.dist([x * mpu for x in points[i]], p) for i, p in probes.items())
        check("usd.points", err <= tol, f"max probe error {err:.3g} m")
    if exp.get("colors") is not None:
        colors = []
        for p in prims:
            pv = UsdGeom.PrimvarsAPI(p).GetPrimvar("displayColor")
            if pv and pv.Get() is not None:
                check("usd.color_interpolation", pv.GetInterpolation() == "vertex", pv.GetInterpolation())
                colors += [tuple(c) for c in pv.Get()]
        if len(colors) == exp["points"]:
            err = max(max(abs(a - b) for a, b in zip(c, e)) for c, e in zip(colors, exp["colors"]))
            check("usd.colors", err <= 1e-6, f"max |displayColor - expected| = {err:.3g}")
        else:
            check("usd.colors", False, f"{len(colors)} displayColor values for {exp['points']} points")
    print(f"TIME usd {time.time() - t0:.2f} s", flush=True)

    # ---------------------------------------------------------------- 2. Blender imports
    t0 = time.time()
    import bpy

    print(f"blender {bpy.app.version_string}", flush=True)

    def curves_objects():
        return [o for o in bpy.context.scene.objects if o.type in ("CURVES", "CURVE")]

    def gather(objs):
        """Curve counts, world-space points and radii of imported curve objects."""
        counts, pts, radii = [], [], []
        for o in objs:
            m = o.matrix_world
            if o.type == "CURVES":
                d = o.data
                pos = [m @ p.position for p in d.points]
                counts += [c.points_length for c in d.curves]
                pts += [tuple(v) for v in pos]
                r = d.attributes.get("radius")
                k = max(m.to_scale())  # radii are in object space: scale them to the world
                radii += [v.value * k for v in r.data] if r is not None else []
            else:
                for s in o.data.splines:
                    sp = s.points if len(s.points) else s.bezier_points
                    counts.append(len(sp))
                    for p in sp:
                        co = p.co
                        pts.append(tuple(m @ co.to_3d()))
                        radii.append(p.radius * max(m.to_scale()))
        return counts, pts, radii

    def compare(tag, scale_to_m):
        objs = curves_objects()
        check(f"{tag}.objects", len(objs) >= 1, f"{[(o.name, o.type) for o in objs]}")
        counts, pts, radii = gather(objs)
        check(f"{tag}.curve_count", len(counts) == exp["curves"], f"{len(counts)} vs {exp['curves']}")
        check(f"{tag}.point_count", len(pts) == exp["points"], f"{len(pts)} vs {exp['points']}")
        check(f"{tag}.vertex_counts", counts == exp["vertex_counts"])
        if len(pts) == exp["points"]:
            err = max(math.dist([x * scale_to_m for x in pts[i]], yup_to_blender(p)) for i, p in probes.items())
            check(f"{tag}.points", err <= tol, f"max probe error {err:.3g} m over {len(probes)} probes")
        if len(radii) == exp["points"]:
            # Blender stores radius = width / 2.
            rel = max(abs(r * 2 * scale_to_m - w) / w for r, w in zip(radii, exp["widths"]))
            check(f"{tag}.widths", rel <= 1e-5, f"2 x radius vs width: max relative difference {rel:.3g}")
        else:
            check(f"{tag}.widths", False, f"{len(radii)} radii for {exp['points']} points")
        return objs

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.usd_import(filepath=exp["usda"])
    objs = compare("blender_usd", 1.0)
    if exp.get("colors") is not None:
        # Blender imports primvars of curves as attributes of the same name (point domain).
        found = []
        for o in objs:
            if o.type == "CURVES":
                a = o.data.attributes.get("displayColor")
                print(f"blender_usd attributes: {[(x.name, x.domain, x.data_type) for x in o.data.attributes]}", flush=True)
                if a is not None and a.domain == "POINT":
                    found += [tuple(v.color[:3]) if hasattr(v, "color") else tuple(v.vector[:3]) for v in a.data]
        if len(found) == exp["points"]:
            err = max(max(abs(a - b) for a, b in zip(c, e)) for c, e in zip(found, exp["colors"]))
            check("blender_usd.colors", err <= 1e-3, f"max |displayColor - expected| = {err:.3g}")
        else:
            check("blender_usd.colors", False, f"{len(found)} displayColor point values for {exp['points']} points")

    bpy.ops.wm.read_factory_settings(use_empty=True)
    units = exp["abc_units_per_metre"]
    bpy.ops.wm.alembic_import(filepath=exp["abc"], scale=1.0 / units, as_background_job=False)
    objs = compare("blender_abc", 1.0)
    print(f"TIME blender_imports {time.time() - t0:.2f} s", flush=True)

    # ---------------------------------------------------------------- 3. Render (Cycles, CPU)
    t0 = time.time()
    render(objs, out_png)
    print(f"TIME render {time.time() - t0:.2f} s", flush=True)

    if failures:
        print(f"FAILED: {', '.join(failures)}")
        sys.exit(1)
    print("ALL CHECKS PASSED")


def render(objs, out_png):
    import bpy
    from mathutils import Vector

    scene = bpy.context.scene
    pts = []
    for o in objs:
        if o.type == "CURVES":
            pts += [o.matrix_world @ p.position for p in o.data.points]
    lo = Vector((min(p.x for p in pts), min(p.y for p in pts), min(p.z for p in pts)))
    hi = Vector((max(p.x for p in pts), max(p.y for p in pts), max(p.z for p in pts)))
    center = (lo + hi) / 2
    size = max((hi - lo).length, 1e-3)

    # Real hair is ~80 µm wide: below a pixel at 256². Widen the strands for the picture only
    # (the checks above ran on the imported values).
    for o in objs:
        if o.type == "CURVES":
            r = o.data.attributes.get("radius")
            if r is not None:
                for v in r.data:
                    v.value = max(v.value, size * 0.0015 / max(o.matrix_world.to_scale()))
        mat = bpy.data.materials.new("hair")
        nt = mat.node_tree
        nt.nodes.clear()
        out = nt.nodes.new("ShaderNodeOutputMaterial")
        bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
        bsdf.inputs["Base Color"].default_value = (0.35, 0.2, 0.08, 1.0)
        bsdf.inputs["Roughness"].default_value = 0.45
        nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
        o.data.materials.append(mat)

    # Camera in front of the face (+Z in our frame is -Y in Blender's), slightly above.
    cam_data = bpy.data.cameras.new("cam")
    cam = bpy.data.objects.new("cam", cam_data)
    scene.collection.objects.link(cam)
    cam.location = center + Vector((size * 0.9, -size * 1.9, size * 0.5))
    direction = center - cam.location
    cam.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
    cam_data.lens = 50
    scene.camera = cam

    light_data = bpy.data.lights.new("key", type="SUN")
    light_data.energy = 4.0
    light = bpy.data.objects.new("key", light_data)
    light.rotation_euler = (0.9, 0.2, 0.6)
    scene.collection.objects.link(light)
    world = bpy.data.worlds.new("world")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.8, 0.82, 0.85, 1.0)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.6
    scene.world = world

    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 16
    scene.cycles.use_denoising = False
    scene.render.resolution_x = 256
    scene.render.resolution_y = 256
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = out_png
    bpy.ops.render.render(write_still=True)
    check("blender.render", True, out_png)


if __name__ == "__main__":
    main()
