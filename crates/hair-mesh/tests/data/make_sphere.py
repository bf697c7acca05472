# Writes sphere.glb: a UV sphere (radius 0.1 m, 12 x 8 segments) with POSITION, NORMAL,
# TEXCOORD_0, COLOR_0 (u8 normalised RGBA) and u16 indices, for Draco/meshopt fixtures.
import json, math, struct
rings, segs, r = 8, 12, 0.1
pos, nrm, uv, col = [], [], [], []
for i in range(rings + 1):
    th = math.pi * i / rings
    for j in range(segs + 1):
        ph = 2 * math.pi * j / segs
        n = (math.sin(th) * math.cos(ph), math.cos(th), math.sin(th) * math.sin(ph))
        pos.append(tuple(r * c for c in n)); nrm.append(n)
        uv.append((j / segs, i / rings))
        col.append((round(255 * j / segs), round(255 * i / rings), 128, 255))
idx = []
for i in range(rings):
    for j in range(segs):
        a, b = i * (segs + 1) + j, (i + 1) * (segs + 1) + j
        if i > 0: idx += [a, a + 1, b]
        if i < rings - 1: idx += [a + 1, b + 1, b]
bin_ = bytearray()
def view(data):
    while len(bin_) % 4: bin_.append(0)
    off = len(bin_); bin_.extend(data); return {"buffer": 0, "byteOffset": off, "byteLength": len(data)}
views = [view(b"".join(struct.pack("<3f", *p) for p in pos)),
         view(b"".join(struct.pack("<3f", *p) for p in nrm)),
         view(b"".join(struct.pack("<2f", *p) for p in uv)),
         view(b"".join(struct.pack("<4B", *p) for p in col)),
         view(b"".join(struct.pack("<H", i) for i in idx))]
while len(bin_) % 4: bin_.append(0)
n = len(pos)
lo = [min(p[k] for p in pos) for k in range(3)]; hi = [max(p[k] for p in pos) for k in range(3)]
doc = {"asset": {"version": "2.0", "generator": "make_sphere.py"}, "scene": 0,
       "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
       "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.6, 0.4, 1.0]}}],
       "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2, "COLOR_0": 3},
                                   "indices": 4, "material": 0, "mode": 4}]}],
       "buffers": [{"byteLength": len(bin_)}], "bufferViews": views,
       "accessors": [{"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi},
                     {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"},
                     {"bufferView": 2, "componentType": 5126, "count": n, "type": "VEC2"},
                     {"bufferView": 3, "componentType": 5121, "normalized": True, "count": n, "type": "VEC4"},
                     {"bufferView": 4, "componentType": 5123, "count": len(idx), "type": "SCALAR"}]}
j = json.dumps(doc, separators=(",", ":")).encode()
while len(j) % 4: j += b" "
total = 12 + 8 + len(j) + 8 + len(bin_)
open("sphere.glb", "wb").write(b"glTF" + struct.pack("<II", 2, total) + struct.pack("<I", len(j)) + b"JSON" + j
                               + struct.pack("<I", len(bin_)) + b"BIN\0" + bytes(bin_))
print(n, "vertices", len(idx) // 3, "triangles")
