#!/usr/bin/env python3
"""Writes scenes/assets/sky_sun.hdr: a 512x256 lat-long HDR sky for
scenes/bunny.toml, in Radiance's RGBE format (flat scanlines), linear:
a blue sky brightening to 2.5 at the horizon, a sun of radiance 400 and
about 2 degrees across, 40 degrees up, and a dim ground. The mapping is
cubeflect's: u = 0.5 + atan2(x, -z) / 2pi, v = acos(y) / pi.
    python3 scenes/assets/make_hdr_sky.py
"""
import math
import os

W, H = 512, 256
SUN = (math.radians(40.0), math.radians(-30.0))  # elevation, azimuth from -Z toward +X
SUN_RADIUS = math.radians(1.0)


def radiance(d):
    x, y, z = d
    if y < 0.0:
        return (0.12, 0.10, 0.08)
    sky = (0.35 + 2.15 * (1.0 - y) ** 4, 0.55 + 1.95 * (1.0 - y) ** 4, 1.0 + 1.5 * (1.0 - y) ** 4)
    el, az = SUN
    s = (math.cos(el) * math.sin(az), math.sin(el), -math.cos(el) * math.cos(az))
    if sum(a * b for a, b in zip(d, s)) > math.cos(SUN_RADIUS):
        return (400.0, 380.0, 330.0)
    return sky


def rgbe(c):
    m = max(c)
    if m < 1e-32:
        return bytes(4)
    e = math.frexp(m)[1]
    f = 256.0 / 2.0 ** e
    return bytes([min(255, int(c[0] * f)), min(255, int(c[1] * f)), min(255, int(c[2] * f)), e + 128])


def main():
    out = bytearray(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y %d +X %d\n" % (H, W))
    for j in range(H):
        theta = (j + 0.5) / H * math.pi
        for i in range(W):
            phi = ((i + 0.5) / W - 0.5) * 2.0 * math.pi
            d = (math.sin(theta) * math.sin(phi), math.cos(theta), -math.sin(theta) * math.cos(phi))
            out += rgbe(radiance(d))
    with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "sky_sun.hdr"), "wb") as f:
        f.write(out)


if __name__ == "__main__":
    main()
