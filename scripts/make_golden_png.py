#!/usr/bin/env python3
"""Golden PNGs for tests/io/png_test.cpp, encoded here with Python's zlib (not stb), so the C++
reader is checked against an independent encoder. Pixel values follow formulas the test recomputes:
  golden_depth16.png  5x3 16-bit grey, value(y, x) = (y * 5 + x) * 4099 % 65536, rows filtered None/Up/Paeth
  golden_rgb8.png     4x3 8-bit RGB,   value(y, x, c) = (y * 64 + x * 16 + c * 85) % 256, filter Sub
Also usable as a checker: `make_golden_png.py --dump FILE` prints the decoded samples of a 16-bit
grey or 8-bit file (filters None/Sub/Up/Average/Paeth), to confirm that what parallax writes reads back here.
"""
import os
import struct
import sys
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "tests", "data")


def chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else (b if pb <= pc else c)


def encode(width, height, bit_depth, color_type, rows, filters):
    """rows: list of lists of samples; filters: one PNG filter type per row (0 None, 1 Sub, 2 Up, 4 Paeth)."""
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[color_type]
    bps = bit_depth // 8
    bpp = channels * bps
    raw_rows = []
    for r in rows:
        b = bytearray()
        for v in r:
            b += v.to_bytes(bps, "big")
        raw_rows.append(bytes(b))
    out = bytearray()
    prev = bytes(len(raw_rows[0]))
    for row, f in zip(raw_rows, filters):
        out.append(f)
        for i, x in enumerate(row):
            a = row[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            pred = {0: 0, 1: a, 2: b, 3: (a + b) // 2, 4: paeth(a, b, c)}[f]
            out.append((x - pred) & 0xFF)
        prev = row
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(bytes(out), 9)) + chunk(b"IEND", b"")


def decode(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "bad signature"
    pos, idat, hdr = 8, b"", None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        (crc,) = struct.unpack(">I", data[pos + 8 + n:pos + 12 + n])
        assert zlib.crc32(kind + body) & 0xFFFFFFFF == crc, "CRC mismatch in %s" % kind
        if kind == b"IHDR":
            hdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    w, h, depth, ctype = hdr[:4]
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[ctype]
    bps = depth // 8
    bpp, stride = channels * bps, w * channels * bps
    raw = zlib.decompress(idat)
    prev, rows = bytearray(stride), []
    for y in range(h):
        f, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            line[i] = (line[i] + {0: 0, 1: a, 2: b, 3: (a + b) // 2, 4: paeth(a, b, c)}[f]) & 0xFF
        rows.append([int.from_bytes(line[i:i + bps], "big") for i in range(0, stride, bps)])
        prev = line
    return (w, h, depth, channels), rows


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--dump":
        info, rows = decode(sys.argv[2])
        print("width %d height %d bits %d channels %d" % info)
        for r in rows:
            print(" ".join(str(v) for v in r))
        return
    os.makedirs(DATA, exist_ok=True)
    depth = [[(y * 5 + x) * 4099 % 65536 for x in range(5)] for y in range(3)]
    with open(os.path.join(DATA, "golden_depth16.png"), "wb") as f:
        f.write(encode(5, 3, 16, 0, depth, [0, 2, 4]))
    rgb = [[(y * 64 + x * 16 + c * 85) % 256 for x in range(4) for c in range(3)] for y in range(3)]
    with open(os.path.join(DATA, "golden_rgb8.png"), "wb") as f:
        f.write(encode(4, 3, 8, 2, rgb, [1, 1, 1]))
    # Round-trip our own decoder on the files we just wrote.
    assert decode(os.path.join(DATA, "golden_depth16.png"))[1] == depth
    assert decode(os.path.join(DATA, "golden_rgb8.png"))[1] == rgb


if __name__ == "__main__":
    main()
