"""Writes the FLIP cross-check fixtures into tests/data/flip/ (run by flip-reference.sh).

Each pair is a reference and a test PNG (8-bit sRGB). Every synthetic picture comes from
integer arithmetic and an integer hash, not from a library's random generator, so the
same script gives the same bytes on any machine and with any NumPy. Three pairs are
crops of a real comparison grid (docs/quality-grid.png). For every pair, NVIDIA's
flip-evaluator gives the mean LDR-FLIP; for a few small ones it also gives the whole
per-pixel map, kept as raw little-endian f32, row-major (<name>.map.f32).

The HDR pairs (tests/data/flip/hdr/) are linear RGB as PFM (little-endian f32, the
bottom row first, as the format has it), scored with NVIDIA's HDR-FLIP (ACES tone
mapper, exposure range and count computed from the reference, the maximum over
exposures); their values come from +, -, *, / on integers and powers of two, except the
render pair (sRGB decoded with the standard formula).

Usage: python flip-reference.py <repo root>
"""

import json
import os
import sys
from importlib import metadata

import flip_evaluator
import numpy as np
from PIL import Image

ROOT = sys.argv[1] if len(sys.argv) > 1 else "."
OUT = os.path.join(ROOT, "tests", "data", "flip")
MASK = np.uint64(0xFFFFFFFFFFFFFFFF)

# lightwave's observer (src/app/quality/flip.rs, default_pixels_per_degree): a 0.7 m
# wide 3840-pixel monitor seen from 0.7 m, passed to FLIP as its viewing conditions.
VIEWING = [0.7, 3840.0, 0.7]

# The pairs whose whole error maps are recorded (small ones: 12-25 KiB each).
WITH_MAP = {"noise", "edges", "checkerboard"}
HDR_WITH_MAP = {"hdr-highlight"}


def hash_u8(seed, h, w, c=3):
    """Per-pixel, per-channel integers in 0..=255 from a splitmix64-style hash."""
    with np.errstate(over="ignore"):
        i = np.arange(h * w * c, dtype=np.uint64) + np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15)
        z = (i + np.uint64(0x9E3779B97F4A7C15)) & MASK
        z = ((z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & MASK
        z = ((z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & MASK
        z = z ^ (z >> np.uint64(31))
    return (z & np.uint64(0xFF)).astype(np.int64).reshape(h, w, c)


def to_u8(a):
    return np.clip(a, 0, 255).astype(np.uint8)


def grid(h, w):
    y, x = np.mgrid[0:h, 0:w]
    return y.astype(np.int64), x.astype(np.int64)


def colourful(h, w):
    """A smooth picture with hue, a bright rectangle and a dark disc (integer maths)."""
    y, x = grid(h, w)
    r = 40 + (x * 180) // max(w - 1, 1)
    g = 30 + (y * 200) // max(h - 1, 1)
    b = 200 - ((x + y) * 150) // (w + h)
    img = np.stack([r, g, b], axis=-1)
    rect = (x >= w // 5) & (x < w // 2) & (y >= h // 4) & (y < (3 * h) // 5)
    img[rect] = [235, 225, 120]
    cx, cy, rad = (2 * w) // 3, h // 2, min(w, h) // 5
    disc = (x - cx) ** 2 + (y - cy) ** 2 <= rad * rad
    img[disc] = [20, 35, 60]
    return img


def shapes(h, w, dx, grey):
    """A white rectangle and a grey disc on black, moved right by dx pixels."""
    y, x = grid(h, w)
    img = np.zeros((h, w, 3), dtype=np.int64)
    rect = (x >= 10 + dx) & (x < 34 + dx) & (y >= 12) & (y < 44)
    img[rect] = 255
    disc = (x - 56 - dx) ** 2 + (y - 30) ** 2 <= 14 * 14
    img[disc] = grey
    return img


def checkerboard(h, w, shift, size=8):
    y, x = grid(h, w)
    on = (((x + shift) // size) + (y // size)) % 2 == 1
    img = np.where(on[..., None], 230, 25)
    return np.broadcast_to(img, (h, w, 3)).copy()


def stripes(h, w):
    """Thin bars of several widths and contrasts: text-like detail that blur removes."""
    y, x = grid(h, w)
    period = 2 + (y // 16)  # 2..6 pixels
    bar = (x % period) < (period // 2 + (period % 2))
    level = np.where(bar, 220, 30 + (y % 16) * 4)
    img = np.stack([level, level - (x % 7) * 3, level], axis=-1)
    return img


def box_blur(img, r=1):
    """(2r+1)² box blur with edge pixels repeated, in integers."""
    h, w, _ = img.shape
    p = np.pad(img, ((r, r), (r, r), (0, 0)), mode="edge")
    acc = np.zeros_like(img)
    for dy in range(2 * r + 1):
        for dx in range(2 * r + 1):
            acc += p[dy : dy + h, dx : dx + w]
    n = (2 * r + 1) ** 2
    return (acc + n // 2) // n


def gradient(h, w):
    y, x = grid(h, w)
    r = (x * 255) // (w - 1)
    g = (y * 255) // (h - 1)
    b = 255 - (x * 255) // (w - 1)
    return np.stack([r, g, b], axis=-1)


def saturated(h, w):
    """Vertical bands of saturated primaries and secondaries."""
    _, x = grid(h, w)
    colours = np.array(
        [[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 0], [0, 255, 255], [255, 0, 255]]
    )
    return colours[(x * len(colours)) // w]


def grid_crop(tile_col, tile_row, x, y, w, h):
    """A crop of one tile of docs/quality-grid.png (tiles 320 × 193 pixels)."""
    img = np.asarray(Image.open(os.path.join(ROOT, "docs", "quality-grid.png")).convert("RGB"))
    ox, oy = tile_col * 320 + x, tile_row * 193 + y
    return img[oy : oy + h, ox : ox + w].astype(np.int64)


def pairs():
    """(name, reference, test, note), every image (h, w, 3) in 0..=255."""
    out = []
    base = colourful(64, 96)
    noise = hash_u8(1, 64, 96) * 41 // 255 - 20  # ±20 per channel
    out.append(("noise", base, base + noise, "96x64 colourful picture, uniform noise of +-20"))
    out.append(("edges", shapes(60, 80, 0, 160), shapes(60, 80, 1, 176), "shapes moved 1 px, disc grey 160 -> 176"))
    c = colourful(72, 128)
    shifted = np.stack([c[..., 0] * 9 // 10, c[..., 1], np.minimum(c[..., 2] + 24, 255)], axis=-1)
    out.append(("colour-shift", c, shifted, "128x72, red x0.9 and blue +24"))
    s = stripes(80, 120)
    out.append(("blur", s, box_blur(s), "120x80 bars 2-6 px, 3x3 box blur"))
    gr = gradient(90, 160)
    out.append(("gradient", gr, (gr // 32) * 32 + 16, "160x90 RGB gradient against 8-level banding"))
    out.append(("checkerboard", checkerboard(48, 64, 0), checkerboard(48, 64, 3), "64x48 8-px checkers shifted 3 px"))
    same = colourful(54, 72)
    out.append(("identical", same, same.copy(), "72x54, the same picture twice"))
    out.append(("black-white", np.zeros((48, 64, 3), np.int64), np.full((48, 64, 3), 255), "64x48 black against white"))
    dark = colourful(60, 100) // 6
    dnoise = hash_u8(2, 60, 100) * 9 // 255 - 4  # ±4
    out.append(("dark-noise", dark, dark + dnoise, "100x60 dark picture (0-42), noise of +-4"))
    sat = saturated(60, 90)
    sat_t = np.roll(sat, 2, axis=1) * 7 // 8
    out.append(("saturated", sat, sat_t, "90x60 saturated bands, moved 2 px and x7/8"))
    # Real renders: the path-traced truth against three modes, same crop of each tile.
    truth = grid_crop(0, 0, 88, 40, 128, 96)
    out.append(("render-accurate", truth, grid_crop(3, 0, 88, 40, 128, 96), "truth vs surface accurate N=5, 128x96"))
    truth = grid_crop(0, 0, 80, 90, 160, 90)
    out.append(("render-reference", truth, grid_crop(3, 1, 80, 90, 160, 90), "truth vs surface ray-cast reference, 160x90"))
    truth = grid_crop(0, 0, 120, 20, 96, 72)
    out.append(("render-volume", truth, grid_crop(2, 2, 120, 20, 96, 72), "truth vs volume accurate N=5, 96x72"))
    return out


def write_pfm(path, img):
    """Colour PFM: "PF", the size, -1.0 (little-endian), then rows bottom to top."""
    h, w, _ = img.shape
    with open(path, "wb") as f:
        f.write(f"PF\n{w} {h}\n-1.0\n".encode("ascii"))
        f.write(np.ascontiguousarray(img[::-1].astype("<f4")).tobytes())


def srgb_to_linear(u8):
    c = u8.astype(np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def hdr_pairs():
    """(name, reference, test, note), linear RGB (h, w, 3) float32, values >= 0."""
    out = []
    # A colourful picture up to 2 with a lamp of ~40, and multiplicative noise of +-10 %.
    base = colourful(64, 96).astype(np.float64) / 127.5
    y, x = grid(64, 96)
    lamp = (x >= 40) & (x < 56) & (y >= 4) & (y < 10)
    base[lamp] = [40.0, 36.0, 30.0]
    noise = 1.0 + (hash_u8(3, 64, 96) - 127.5) / 1275.0
    out.append(("hdr-noise", base, base * noise, "96x64 picture up to 2, lamp 40, noise x(1 +- 0.1)"))
    # Eight octaves left to right (1/32 .. 8), tinted, against 1.25 x brighter.
    y, x = grid(48, 128)
    octave = np.power(2.0, (x // 16) - 5) * (1.0 + (x % 16) / 16.0)
    tint = np.stack([np.ones_like(y), 0.75 + (y % 12) / 48.0, 0.5 + (y // 12) / 8.0], axis=-1)
    ramp = octave[..., None] * tint
    out.append(("hdr-exposure", ramp, ramp * 1.25, "128x48 ramp over 8 octaves (1/32..8), test x1.25"))
    # A dim room with a hot spot of 120, moved 2 px and halved.
    def hot(dx, value):
        y, x = grid(60, 80)
        img = np.stack([0.05 + x / 320.0, 0.08 + y / 300.0, 0.3 - (x + y) / 700.0], axis=-1)
        spot = (x - 30 - dx) ** 2 + (y - 30) ** 2 <= 25
        img[spot] = [value, value * 0.9, value * 0.7]
        return img
    out.append(("hdr-highlight", hot(0, 120.0), hot(2, 60.0), "80x60 dim (0.05-0.3), spot 120 moved 2 px and halved"))
    # A real render, linear, x2, with its ceiling lamp's rows lifted to 25.
    def render(tile_col, tile_row):
        img = srgb_to_linear(grid_crop(tile_col, tile_row, 88, 40, 128, 96)) * 2.0
        img[:3, 40:88] = [25.0, 24.0, 20.0]
        return img
    out.append(("hdr-render", render(0, 0), render(3, 0), "truth vs surface accurate N=5 crop, linear x2, lamp 25"))
    same = colourful(54, 72).astype(np.float64) / 25.5
    out.append(("hdr-identical", same, same.copy(), "72x54 picture up to 10, twice"))
    return out


def hdr_main(version):
    out_dir = os.path.join(OUT, "hdr")
    os.makedirs(out_dir, exist_ok=True)
    records = []
    for name, ref, test, note in hdr_pairs():
        ref = np.ascontiguousarray(ref.astype(np.float32))
        test = np.ascontiguousarray(test.astype(np.float32))
        write_pfm(os.path.join(out_dir, f"{name}.ref.pfm"), ref)
        write_pfm(os.path.join(out_dir, f"{name}.test.pfm"), test)
        error_map, mean, params = flip_evaluator.evaluate(
            ref, test, "HDR", applyMagma=False, computeMeanError=True, parameters={"vc": VIEWING}
        )
        error_map = np.asarray(error_map, dtype=np.float32).reshape(ref.shape[0], ref.shape[1])
        record = {
            "name": name,
            "note": note,
            "width": int(ref.shape[1]),
            "height": int(ref.shape[0]),
            "mean": float(mean),
            "map_mean": float(np.mean(error_map, dtype=np.float64)),
            "start_exposure": float(params["startExposure"]),
            "stop_exposure": float(params["stopExposure"]),
            "num_exposures": int(params["numExposures"]),
            "tonemapper": str(params["tonemapper"]),
        }
        if name in HDR_WITH_MAP:
            record["map"] = f"{name}.map.f32"
            error_map.astype("<f4").tofile(os.path.join(out_dir, record["map"]))
        records.append(record)
        print(
            f"{name:18} {ref.shape[1]:4}x{ref.shape[0]:<4} HDR mean {mean:.6f} (of its map: {record['map_mean']:.6f}),"
            f" exposures {record['start_exposure']:.3f}..{record['stop_exposure']:.3f} x{record['num_exposures']}"
        )
    doc = {
        "implementation": "flip-evaluator (NVIDIA's FLIP, Python bindings to its C++), HDR",
        "version": version,
        "pixels_per_degree": float(params["ppd"]),
        "viewing_conditions": {"distance_m": VIEWING[0], "width_px": VIEWING[1], "width_m": VIEWING[2]},
        "image_format": "PFM: PF, width height, -1.0, little-endian f32 RGB, bottom row first",
        "map_format": "raw little-endian f32, row-major from the top row, width x height",
        "pairs": records,
    }
    with open(os.path.join(out_dir, "reference.json"), "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"HDR: {len(records)} pairs in {out_dir}")


# Rectangles (x0, y0, x1, y1, half-open) of some pairs, for `lightwave score --crop`:
# NVIDIA's FLIP of the cropped images (HDR: exposures from the cropped reference).
CROPS = [
    ("render-accurate", False, (16, 8, 112, 72)),
    ("edges", False, (5, 10, 45, 50)),
    ("hdr-highlight", True, (10, 12, 70, 48)),
    ("hdr-render", True, (0, 0, 64, 40)),
]


def read_pfm(path):
    with open(path, "rb") as f:
        assert f.readline().strip() == b"PF"
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    return data.reshape(h, w, 3)[::-1]


def crops_main():
    records = []
    for name, hdr, (x0, y0, x1, y1) in CROPS:
        if hdr:
            load = lambda which: read_pfm(os.path.join(OUT, "hdr", f"{name}.{which}.pfm"))
        else:
            load = lambda which: np.asarray(Image.open(os.path.join(OUT, f"{name}.{which}.png")).convert("RGB")).astype(np.float32) / np.float32(255.0)
        ref = np.ascontiguousarray(load("ref")[y0:y1, x0:x1], dtype=np.float32)
        test = np.ascontiguousarray(load("test")[y0:y1, x0:x1], dtype=np.float32)
        error_map, mean, _ = flip_evaluator.evaluate(
            ref, test, "HDR" if hdr else "LDR", applyMagma=False, computeMeanError=True, parameters={"vc": VIEWING}
        )
        map_mean = float(np.mean(np.asarray(error_map, dtype=np.float32), dtype=np.float64))
        records.append({"name": name, "hdr": hdr, "crop": [x0, y0, x1, y1], "mean": float(mean), "map_mean": map_mean})
        print(f"{name:18} crop {x0},{y0},{x1},{y1} {'HDR' if hdr else 'LDR'} mean {mean:.6f} (of its map: {map_mean:.6f})")
    with open(os.path.join(OUT, "crops.json"), "w") as f:
        json.dump({"pairs": records}, f, indent=1)
        f.write("\n")


def main():
    os.makedirs(OUT, exist_ok=True)
    version = metadata.version("flip-evaluator")
    records = []
    for name, ref, test, note in pairs():
        ref, test = to_u8(ref), to_u8(test)
        Image.fromarray(ref, "RGB").save(os.path.join(OUT, f"{name}.ref.png"))
        Image.fromarray(test, "RGB").save(os.path.join(OUT, f"{name}.test.png"))
        # FLIP reads LDR input as sRGB in [0, 1], as the project does (byte / 255).
        r = np.ascontiguousarray(ref.astype(np.float32) / np.float32(255.0))
        t = np.ascontiguousarray(test.astype(np.float32) / np.float32(255.0))
        error_map, mean, params = flip_evaluator.evaluate(
            r, t, "LDR", inputsRGB=True, applyMagma=False, computeMeanError=True, parameters={"vc": VIEWING}
        )
        error_map = np.asarray(error_map, dtype=np.float32).reshape(ref.shape[0], ref.shape[1])
        record = {
            "name": name,
            "note": note,
            "width": int(ref.shape[1]),
            "height": int(ref.shape[0]),
            # The mean as the package reports it: its C++ sums the map in float32, which
            # drifts on large or uniform maps (0.967365 for a map that is 0.967388
            # everywhere), so the float64 mean of its own map is recorded too.
            "mean": float(mean),
            "map_mean": float(np.mean(error_map, dtype=np.float64)),
            "p99": float(np.percentile(error_map, 99)),
        }
        if name in WITH_MAP:
            record["map"] = f"{name}.map.f32"
            error_map.astype("<f4").tofile(os.path.join(OUT, record["map"]))
        records.append(record)
        print(f"{name:18} {ref.shape[1]:4}x{ref.shape[0]:<4} mean {mean:.6f} (of its map: {record['map_mean']:.6f})")
    doc = {
        "implementation": "flip-evaluator (NVIDIA's FLIP, Python bindings to its C++), LDR",
        "version": version,
        "pixels_per_degree": float(params["ppd"]),
        "viewing_conditions": {"distance_m": VIEWING[0], "width_px": VIEWING[1], "width_m": VIEWING[2]},
        "map_format": "raw little-endian f32, row-major, width x height",
        "pairs": records,
    }
    with open(os.path.join(OUT, "reference.json"), "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"flip-evaluator {version}, {params['ppd']:.4f} PPD: {len(records)} pairs in {OUT}")
    hdr_main(version)
    crops_main()


if __name__ == "__main__":
    main()
