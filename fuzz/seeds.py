#!/usr/bin/env python3
"""Writes the committed seed corpora under fuzz/corpus/<target>/: small crafted inputs (valid files of every
format and encoding the readers handle, and the hostile headers that once exhausted memory). Standard library
only. Run from anywhere: python3 fuzz/seeds.py"""

import json
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))


def put(target, name, data):
    d = os.path.join(HERE, "corpus", target)
    os.makedirs(d, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


# ---------------------------------------------------------------- OpenEXR (scanline, single part)

def attribute(name, kind, value):
    return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(value)) + value


def chlist(names, pixel_type):
    out = b""
    for n in sorted(names):
        out += n.encode() + b"\0" + struct.pack("<iBBBBii", pixel_type, 0, 0, 0, 0, 1, 1)
    return out + b"\0"


def exr_header(width, height, names, pixel_type, compression):
    window = struct.pack("<iiii", 0, 0, width - 1, height - 1)
    return (b"\x76\x2f\x31\x01" + struct.pack("<I", 2)
            + attribute("channels", "chlist", chlist(names, pixel_type))
            + attribute("compression", "compression", bytes([compression]))
            + attribute("dataWindow", "box2i", window)
            + attribute("displayWindow", "box2i", window)
            + attribute("lineOrder", "lineOrder", b"\0")
            + attribute("pixelAspectRatio", "float", struct.pack("<f", 1.0))
            + attribute("screenWindowCenter", "v2f", struct.pack("<ff", 0, 0))
            + attribute("screenWindowWidth", "float", struct.pack("<f", 1.0))
            + b"\0")


def zip_compress(raw):
    # OpenEXR's ZIP: interleave the bytes (even then odd), delta predictor, zlib
    half = (len(raw) + 1) // 2
    t = bytearray(len(raw))
    t[:half] = raw[0::2]
    t[half:] = raw[1::2]
    p = t[0] if t else 0
    for i in range(1, len(t)):
        d = (t[i] - p + 128 + 256) & 0xFF
        p = t[i]
        t[i] = d
    z = zlib.compress(bytes(t))
    return z if len(z) < len(raw) else raw


def exr(width, height, names, pixel_type, compression, value):
    fmt = {1: "<e", 2: "<f", 0: "<I"}[pixel_type]
    lines_per_block = {0: 1, 2: 1, 3: 16}[compression]
    header = exr_header(width, height, names, pixel_type, compression)
    blocks = []
    for y0 in range(0, height, lines_per_block):
        raw = b""
        for y in range(y0, min(height, y0 + lines_per_block)):
            for c, n in enumerate(sorted(names)):
                for x in range(width):
                    v = value(x, y, c)
                    raw += struct.pack(fmt, int(v) if pixel_type == 0 else v)
        data = raw if compression == 0 else zip_compress(raw)
        blocks.append(struct.pack("<ii", y0, len(data)) + data)
    offset = len(header) + 8 * len(blocks)
    table = b""
    for b in blocks:
        table += struct.pack("<Q", offset)
        offset += len(b)
    return header + table + b"".join(blocks)


def pattern(x, y, c):
    return 0.25 * (x + 1) + 0.5 * y + 2.0 * c


put("decode_exr", "rgb_float_none_4x2.exr", exr(4, 2, "RGB", 2, 0, pattern))
put("decode_exr", "rgb_half_zip_8x4.exr", exr(8, 4, "RGB", 1, 3, pattern))
put("decode_exr", "y_half_zips_4x4.exr", exr(4, 4, "Y", 1, 2, pattern))
put("decode_exr", "rgba_uint_none_2x2.exr", exr(2, 2, "ABGR", 0, 0, lambda x, y, c: x + 2 * y + c))
put("decode_exr", "z_only_float_3x1.exr", exr(3, 1, "Z", 2, 0, pattern))
# the hostile header: 100000 x 100000 uncompressed, no offset table, no data
put("decode_exr", "huge_header.exr", exr_header(100000, 100000, "Y", 2, 0))

# ---------------------------------------------------------------- Radiance RGBE

def rgbe(r, g, b):
    import math
    m = max(r, g, b)
    if m < 1e-32:
        return bytes(4)
    f, e = math.frexp(m)
    s = f * 256.0 / m
    return bytes([int(r * s), int(g * s), int(b * s), e + 128])


def hdr_header(width, height):
    return f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\nEXPOSURE=1.0\n\n-Y {height} +X {width}\n".encode()


flat = hdr_header(4, 2) + b"".join(rgbe(*[pattern(x, y, c) for c in range(3)]) for y in range(2) for x in range(4))
put("decode_hdr", "flat_4x2.hdr", flat)


def rle_channel(values):
    # a run of the first value (4 long), then the rest as one literal
    out = bytes([128 + 4, values[0]])
    rest = values[4:]
    return out + bytes([len(rest)]) + bytes(rest)


rle = hdr_header(8, 2)
for y in range(2):
    px = [rgbe(*[0.5 + (x >= 4) * pattern(x, y, c) for c in range(3)]) for x in range(8)]
    rle += bytes([2, 2, 0, 8])
    for c in range(4):
        rle += rle_channel([p[c] for p in px])
put("decode_hdr", "rle_8x2.hdr", rle)
# the hostile header: 55 bytes claiming 100000 x 100000
put("decode_hdr", "huge_header.hdr", b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 100000\n")

# ---------------------------------------------------------------- PNG

def chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def png(width, height, depth, colour, rows, extra=b""):
    ihdr = struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, 0)
    raw = b"".join(b"\0" + r for r in rows)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + extra + chunk(b"IDAT", zlib.compress(raw))
            + chunk(b"IEND", b""))


put("decode_png", "rgb8_4x2.png", png(4, 2, 8, 2, [bytes((x * 60 + c * 20 + y * 7) % 256 for x in range(4) for c in range(3)) for y in range(2)]))
put("decode_png", "grey16_3x3.png", png(3, 3, 16, 0, [b"".join(struct.pack(">H", (x + 3 * y) * 7000) for x in range(3)) for y in range(3)]))
put("decode_png", "rgba8_2x2.png", png(2, 2, 8, 6, [bytes([255, 0, 0, 128, 0, 255, 0, 255]), bytes([0, 0, 255, 0, 9, 9, 9, 9])]))
put("decode_png", "palette_2x2.png", png(2, 2, 8, 3, [bytes([0, 1]), bytes([1, 0])], chunk(b"PLTE", bytes([10, 20, 30, 200, 100, 0]))))
put("decode_png", "grey_alpha8_2x1.png", png(2, 1, 8, 4, [bytes([10, 255, 200, 0])]))
huge_ihdr = struct.pack(">IIBBBBB", 100000, 100000, 8, 2, 0, 0, 0)
put("decode_png", "huge_header.png", b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", huge_ihdr) + chunk(b"IDAT", zlib.compress(b""))
    + chunk(b"IEND", b""))

# ---------------------------------------------------------------- CSV samples

put("csv", "values.csv", "x,y,z,value\n0,0,1,1.5\n1,0,0,2\n0,1,0,-3\n")
put("csv", "rgb_weight_crlf.csv", "x,y,z,r,g,b,weight\r\n0,0,1,1,2,3,0.5\r\n\r\n1,0,0,4,5,6,1\r\n")
put("csv", "bom_spaces.csv", "\ufeffX, Y, Z, Value\n 0.3 , 0.4 , 0.866 , 7 \n")
put("csv", "extreme_directions.csv", "x,y,z,value\n1e308,1e308,1e308,1\n1e-320,0,0,2\n-5e-324,0,0,3\n")
put("csv", "four_channels.csv", "x,y,z,a,b,c,d\n0,0,-1,1,2,3,4\n")
put("csv", "zero_direction.csv", "x,y,z,value\n0,0,0,1\n")

# ---------------------------------------------------------------- model files

basis = {"format": "sfr-model", "version": 1, "kind": "basis", "family": "sh", "degree": 1, "channels": 1,
         "index": [[0, 0], [1, -1], [1, 0], [1, 1]], "coefficients": [[1.0, 0.0, 0.5, 0.0]],
         "fit": {"method": "lsq", "regularization": 0.0, "window": "none", "window_strength": None, "condition": 1.0},
         "metrics": None, "input": {"path": "x.csv"}}
put("basis_model_json", "sh1.json", json.dumps(basis))
hsh = dict(basis, family="hsh", degree=1, channels=3, coefficients=[[1.0, 0.1, 0.2, 0.3]] * 3,
           fit=dict(basis["fit"], method="projection", window="sloan", window_strength=0.5))
put("basis_model_json", "hsh1_rgb.json", json.dumps(hsh))
put("basis_model_json", "h4.json", json.dumps(dict(basis, family="h4", index=[[0, 0], [1, -1], [1, 0], [1, 1]])))

vmf = {"format": "sfr-model", "version": 1, "kind": "mixture", "lobe": "vmf", "scale": 1,
       "components": [{"weight": 1, "axis": [0, 0, 1], "sharpness": [4]}]}
put("mixture_json", "vmf1.json", json.dumps(vmf))
aniso = {"format": "sfr-model", "version": 2, "kind": "mixture", "lobe": "cosine-aniso", "scale": 2.5,
         "components": [{"weight": 0.25, "axis": [0, 0, 1], "tangent": [1, 0, 0], "sharpness": [3, 40]},
                        {"weight": 0.75, "axis": [0, 1, 0], "tangent": [0, 0, 1], "sharpness": [10, 1]}],
         "colour": {"channels": 3, "amplitudes": [[1, 2, 3], [0, 0.5, 0]]}}
put("mixture_json", "cosine_aniso2_colour.json", json.dumps(aniso))
for lobe, s in [("beckmann", [0.3]), ("beckmann-aniso", [0.1, 2.0]), ("gaussian-a", [100]), ("cosine", [0])]:
    doc = dict(vmf, lobe=lobe, components=[{"weight": 1, "axis": [0.6, 0, 0.8], "tangent": [0.8, 0, -0.6], "sharpness": s}])
    put("mixture_json", f"{lobe}.json", json.dumps(doc))

# ---------------------------------------------------------------- directions

for i, d in enumerate(["0,0,1", " -1 , 2 ,3 ", "1e308,1e308,1e308", "1e-320,0,0", "-5e-324,0,0", "nan,0,1",
                       "0,0,0", "0,0", "1,2,3,4", "inf,-inf,0", "0x1p3,1,1", "+.5e-3,-0.,1E2"]):
    put("parse_direction", f"dir_{i:02}.txt", d)
