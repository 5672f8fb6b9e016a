#!/usr/bin/env python3
"""Cross-check shadelab's own peers against other builds of the same peers.

usage: crosscheck.py --gl OWN OTHER --euc OWN OTHER --case NAME:MODE:WxH:OBJ[:EYE:TARGET:FOV] ...
                     [--repeats R] [--frames N] [--warmup N] [--dir DIR]

For every case: one image from each of the four programs (PPM or PNG, by
--out's extension), compared pixel for pixel (own vs other); then R rounds of
timed runs, interleaved own, other, other, own ... (llvmpipe with
LP_NUM_THREADS=1 and 2, euc with 1 thread), and a markdown table of the
median over the rounds of each run's median frame, with the spread
(max - min) / median. python3 stdlib only (PNG decoding through zlib).
"""
import json
import os
import struct
import subprocess
import sys
import zlib


def read_ppm(path):
    with open(path, "rb") as f:
        data = f.read()
    parts = data.split(maxsplit=4)
    if parts[0] != b"P6" or parts[3] != b"255":
        raise ValueError(f"{path}: not an 8-bit binary PPM")
    w, h = int(parts[1]), int(parts[2])
    return w, h, parts[4][: w * h * 3]


def read_png(path):
    """RGB bytes of an 8-bit RGB/RGBA non-interlaced PNG."""
    with open(path, "rb") as f:
        data = f.read()
    pos, idat, w = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos : pos + 8])
        body = data[pos + 8 : pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype, _, _, lace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or ctype not in (2, 6) or lace:
                raise ValueError(f"{path}: only 8-bit RGB/RGBA, non-interlaced")
            bpp = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = w * bpp
    out, prev = bytearray(), bytearray(stride)
    for y in range(h):
        ft, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], prev[i - bpp] if i >= bpp else 0
            if ft == 1:
                line[i] = (line[i] + a) & 255
            elif ft == 2:
                line[i] = (line[i] + b) & 255
            elif ft == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif ft == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        prev = line
        for x in range(w):
            out += line[x * bpp : x * bpp + 3]
    return w, h, bytes(out)


def read_image(path):
    return read_png(path) if path.endswith(".png") else read_ppm(path)


def diff(a, b):
    """(pixels that differ, largest channel difference)."""
    wa, ha, pa = read_image(a)
    wb, hb, pb = read_image(b)
    if (wa, ha) != (wb, hb):
        return None
    n, worst = 0, 0
    for i in range(0, len(pa), 3):
        if pa[i : i + 3] != pb[i : i + 3]:
            n += 1
            worst = max(worst, *(abs(pa[i + k] - pb[i + k]) for k in range(3)))
    return n, worst


def run(cmd, env=None):
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    lines = [l for l in r.stdout.splitlines() if l.startswith("{")]
    if r.returncode != 0 or not lines:
        sys.exit(f"crosscheck: failed: {' '.join(cmd)}\n{r.stderr}")
    j = json.loads(lines[-1])
    return j.get("draw_ms_median", j.get("frame_ms_median"))


def median(v):
    v = sorted(v)
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def main(argv):
    gl = euc = None
    cases, opt = [], {"--repeats": 3, "--frames": 20, "--warmup": 3, "--dir": "crosscheck"}
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in ("--gl", "--euc") and i + 2 < len(argv):
            gl, euc = (argv[i + 1 : i + 3], euc) if a == "--gl" else (gl, argv[i + 1 : i + 3])
            i += 3
        elif a == "--case" and i + 1 < len(argv):
            f = argv[i + 1].split(":")
            if len(f) not in (4, 7):
                sys.exit(f"crosscheck: --case {argv[i + 1]}: NAME:MODE:WxH:OBJ[:EYE:TARGET:FOV]")
            w, h = f[2].split("x")
            cam = ["--eye", f[4], "--target", f[5], "--fov", f[6]] if len(f) == 7 else []
            cases.append((f[0], f[1], w, h, f[3], cam))
            i += 2
        elif a in opt and i + 1 < len(argv):
            opt[a] = argv[i + 1] if a == "--dir" else int(argv[i + 1])
            i += 2
        else:
            sys.exit(__doc__)
    if not gl or not euc or not cases:
        sys.exit(__doc__)
    repeats, frames, warmup, out = opt["--repeats"], opt["--frames"], opt["--warmup"], opt["--dir"]
    os.makedirs(out, exist_ok=True)
    env = lambda t: dict(os.environ, LP_NUM_THREADS=str(t))
    tools = [  # (label, binary, LP_NUM_THREADS or euc threads)
        ("llvmpipe own", gl[0], 1), ("llvmpipe shared", gl[1], 1),
        ("llvmpipe own", gl[0], 2), ("llvmpipe shared", gl[1], 2),
        ("euc own", euc[0], 1), ("euc shared", euc[1], 1),
    ]
    rows = []
    loads = []
    for name, mode, w, h, obj, cam in cases:
        scene = ["--obj", obj, "--mode", mode, "--width", w, "--height", h] + cam
        img = {}
        for label, exe, t in tools:
            if t != 1:
                continue
            # The shared euc harness writes PNG only; the others PPM.
            ext = "png" if label == "euc shared" else "ppm"
            path = os.path.join(out, f"{name}-{label.replace(' ', '-')}.{ext}")
            run([exe] + scene + ["--frames", "1", "--warmup", "1", "--out", path], env(2))
            img[label] = path
        dgl = diff(img["llvmpipe own"], img["llvmpipe shared"])
        deuc = diff(img["euc own"], img["euc shared"])
        ms = {}
        for r in range(repeats):
            # ABBA: odd rounds run the other build of each pair first.
            order = tools if r % 2 == 0 else [tools[i ^ 1] for i in range(len(tools))]
            for label, exe, t in order:
                loads.append(os.getloadavg()[0])
                extra = ["--threads", "1"] if label.startswith("euc") else []
                ms.setdefault((label, t), []).append(
                    run([exe] + scene + ["--frames", str(frames), "--warmup", str(warmup)] + extra, env(t))
                )
        rows.append((name, dgl, deuc, ms))
    print(f"repeats {repeats}, frames {frames}, warm-up {warmup}; "
          f"load1 median {median(loads):.1f}, max {max(loads):.1f}")
    print()
    print("| case | tool | threads | own ms | shared ms | own/shared | spread own | spread shared | image |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, dgl, deuc, ms in rows:
        for kind, t, d in (("llvmpipe", 1, dgl), ("llvmpipe", 2, dgl), ("euc", 1, deuc)):
            a, b = ms[(f"{kind} own", t)], ms[(f"{kind} shared", t)]
            sp = lambda v: f"{100 * (max(v) - min(v)) / median(v):.0f} %"
            same = "identical" if d == (0, 0) else f"{d[0]} px differ (max {d[1]})" if d else "size differs"
            print(f"| {name} | {kind} | {t} | {median(a):.2f} | {median(b):.2f} | "
                  f"{median(a) / median(b):.3f} | {sp(a)} | {sp(b)} | {same} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
