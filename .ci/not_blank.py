"""Fails unless the PNG given has real content: decodes it with the standard library only."""
import struct
import sys
import zlib

path = sys.argv[1]
data = open(path, "rb").read()
if data[:8] != b"\x89PNG\r\n\x1a\n":
    sys.exit(f"{path}: not a PNG")
pos, idat, width, height = 8, b"", 0, 0
while pos < len(data):
    length, kind = struct.unpack(">I4s", data[pos:pos + 8])
    body = data[pos + 8:pos + 8 + length]
    if kind == b"IHDR":
        width, height = struct.unpack(">II", body[:8])
    elif kind == b"IDAT":
        idat += body
    pos += 12 + length
raw = zlib.decompress(idat)
counts = {}
for b in raw[::7]:
    counts[b] = counts.get(b, 0) + 1
dominant = max(counts.values()) / sum(counts.values())
print(f"{path}: {width}x{height}, {len(counts)} distinct byte values, dominant {dominant:.3f}")
if width < 1000 or height < 1000 or len(counts) < 32 or dominant > 0.995:
    sys.exit(f"{path}: the screenshot is blank or too small")
