#!/usr/bin/env python3
"""Markdown tables from scripts/bench.sh's JSON lines (python3 stdlib only).

usage: bench_report.py [--header FILE] RESULTS.jsonl

Every line is one run: {"section", "case", "tool", "threads", "rep",
"pixels_shaded", "load1", "out"}, where "out" is the tool's own JSON line
(null when the run failed); "tool" is shadelab, baseline (another commit's
shadelab, in the reference section), llvmpipe or euc. A cell is the median over the repeats of the
runs' median frame times (shadelab/euc `frame_ms_median`, glref
`draw_ms_median`, i.e. draw + glFinish).
"""
import json
import os
import statistics
import sys
from collections import defaultdict

MAIN_CASES = {
    "a": "1920x1080 sphere:256x128 phong",
    "b": "1920x1080 sphere:256x128 gouraud",
    "c": "1920x1080 sphere:1024x512 phong",
    "d": "512x512 bunny phong",
}
REFERENCE_CASES = {
    "sphere": "512x512 sphere:16x8",
    "torus": "512x512 torus:48x24",
}
SKIPS = [
    ("one_phong", "one sphere, phong, ks 0.5 (baseline)"),
    ("ten_back_to_front", "ten spheres back to front (nearest last)"),
    ("ten_front_to_back", "ten spheres front to back (nearest first)"),
    ("ten_merged_back_to_front", "ten spheres in one OBJ, back to front"),
    ("one_phong_ks0", "one sphere, phong, ks 0"),
    ("one_gouraud", "one sphere, gouraud, ks 0.5"),
    ("one_gouraud_ks0", "one sphere, gouraud, ks 0"),
    ("one_exact_hit", "one sphere, exact-hit, ks 0.5"),
]


def ms_of(out):
    for k in ("frame_ms_median", "draw_ms_median"):
        if k in out:
            return float(out[k])
    return None


class Runs:
    def __init__(self, lines):
        self.ms = defaultdict(list)  # (section, case, tool, threads) -> [ms]
        self.failed = defaultdict(int)
        self.pixels = {}  # (section, case) -> shadelab pixels shaded
        self.tris = {}  # (section, case) -> triangles
        self.size = {}  # (section, case) -> (w, h)
        self.loads = []
        for rec in lines:
            if rec.get("load1") is not None:
                self.loads.append(float(rec["load1"]))
            key = (rec["section"], rec["case"], rec["tool"], rec["threads"])
            out = rec.get("out")
            if not out:
                self.failed[key] += 1
                continue
            ms = ms_of(out)
            if ms is None:
                self.failed[key] += 1
                continue
            self.ms[key].append(ms)
            sc = (rec["section"], rec["case"])
            if rec["tool"] == "shadelab" and rec.get("pixels_shaded") is not None:
                self.pixels[sc] = rec["pixels_shaded"]
            if "triangles" in out:
                self.tris.setdefault(sc, out["triangles"])
            if "width" in out:
                self.size.setdefault(sc, (out["width"], out["height"]))

    def med(self, section, case, tool, threads):
        v = self.ms.get((section, case, tool, threads))
        return statistics.median(v) if v else None

    def spread(self):
        """Largest (max - min) / median over the cells with >1 run."""
        worst = 0.0
        for v in self.ms.values():
            if len(v) > 1:
                worst = max(worst, (max(v) - min(v)) / statistics.median(v))
        return worst

    def cases(self, section):
        seen = []
        for s, c, _, _ in self.ms:
            if s == section and c not in seen:
                seen.append(c)
        return seen


def f_ms(x):
    if x is None:
        return "–"
    return f"{x:.1f}" if x >= 10 else f"{x:.2f}"


def f_ratio(a, b):
    return "–" if a is None or b is None or b == 0 else f"{a / b:.2f}"


def f_ns(ms, n):
    return "–" if ms is None or not n else f"{ms * 1e6 / n:.1f}"


def table(head, rows):
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" if i == 0 else "---:" for i in range(len(head))) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def main(argv):
    header = None
    args = list(argv)
    if args[:1] == ["--header"]:
        header = args[1]
        args = args[2:]
    if len(args) != 1:
        sys.stderr.write(__doc__)
        return 2
    with open(args[0]) as f:
        runs = Runs(json.loads(l) for l in f if l.strip())
    parts = []
    if header:
        with open(header) as f:
            parts.append("\n".join("    " + l.rstrip() for l in f))

    if runs.cases("main"):
        rows = []
        for c in [c for c in MAIN_CASES if c in runs.cases("main")]:
            m = lambda tool, t: runs.med("main", c, tool, t)
            s1, s2 = m("shadelab", 1), m("shadelab", 2)
            l1, l2, e1 = m("llvmpipe", 1), m("llvmpipe", 2), m("euc", 1)
            tris = runs.tris.get(("main", c))
            label = f"({c}) {MAIN_CASES[c]}" + (f", {tris:,} tris" if tris else "")
            rows.append([label, f_ms(s1), f_ms(s2), f_ms(l1), f_ms(l2), f_ms(e1),
                         f_ratio(s2, l2), f_ratio(s1, e1), f_ratio(s1, s2)])
        parts.append(
            "### Frame time, ms (median of per-run medians)\n\n"
            + table(["case", "shadelab 1t", "shadelab 2t", "llvmpipe 1t", "llvmpipe 2t", "euc 1t",
                     "shadelab/llvmpipe 2t", "shadelab/euc 1t", "shadelab 2t speed-up"], rows)
            + "\n\nRatios are time ratios (< 1: shadelab is faster); speed-up = 1t / 2t."
            " llvmpipe is draw + glFinish (LP_NUM_THREADS = threads)."
        )

    for section, title, first in (
        ("tris", "Frame time vs triangle count (1920x1080, phong, 2 threads)", "mesh"),
        ("res", "Frame time vs resolution (sphere:256x128, phong, 2 threads)", "size"),
    ):
        cases = runs.cases(section)
        if not cases:
            continue
        rows = []
        for c in cases:
            s2 = runs.med(section, c, "shadelab", 2)
            l2 = runs.med(section, c, "llvmpipe", 2)
            tris = runs.tris.get((section, c))
            px = runs.pixels.get((section, c))
            w, h = runs.size.get((section, c), (0, 0))
            name = f"sphere:{c}" if section == "tris" else c
            rows.append([name, f"{tris:,}" if tris else "–", f"{w * h:,}", f"{px:,}" if px else "–",
                         f_ms(s2), f_ms(l2), f_ratio(s2, l2), f_ns(s2, tris), f_ns(s2, px)])
        parts.append(
            f"### {title}\n\n"
            + table([first, "triangles", "pixels", "shaded px", "shadelab ms", "llvmpipe ms",
                     "shadelab/llvmpipe", "shadelab ns/triangle", "shadelab ns/shaded px"], rows)
            + "\n\nns/triangle and ns/shaded px divide the whole frame time by the count"
            " (shaded px: shadelab's own count of pixels shaded, overdraw included)."
        )

    cases = runs.cases("skips")
    if cases:
        base = runs.med("skips", "one_phong", "shadelab", 1)
        base_px = runs.pixels.get(("skips", "one_phong"))
        rows = []
        for c, label in SKIPS:
            if c not in cases:
                continue
            ms = runs.med("skips", c, "shadelab", 1)
            px = runs.pixels.get(("skips", c))
            tris = runs.tris.get(("skips", c))
            rows.append([label, f"{tris:,}" if tris else "–", f_ms(ms), f_ratio(ms, base),
                         f"{px:,}" if px else "–", f_ratio(px, base_px), f_ns(ms, px)])
        parts.append(
            "### Skipped work (shadelab, 1920x1080, sphere:256x128, 1 thread)\n\n"
            + table(["scene", "triangles", "ms", "× baseline ms", "shaded px", "× baseline px",
                     "ns/shaded px"], rows)
            + "\n\nTen spheres: sphere:256x128 at z = -9 … 0 (camera at z = 3), all covered by"
            " the nearest one."
        )

    cases = runs.cases("reference")
    if cases:
        has_base = any(runs.med("reference", c, "baseline", t) is not None for c in cases for t in (1, 2))
        rows = []
        for c in [c for c in REFERENCE_CASES if c in cases]:
            for t in (1, 2):
                cur = runs.med("reference", c, "shadelab", t)
                if cur is None:
                    continue
                row = [REFERENCE_CASES[c], str(t)]
                if has_base:
                    base = runs.med("reference", c, "baseline", t)
                    row += [f_ms(base), f_ms(cur), f_ratio(base, cur)]
                else:
                    row += [f_ms(cur)]
                rows.append(row)
        head = ["case", "threads"] + (["baseline ms", "shadelab ms", "speed-up"] if has_base else ["shadelab ms"])
        parts.append(
            "### Reference frame time, ms (4x4 samples per pixel)\n\n"
            + table(head, rows)
            + ("\n\nspeed-up = baseline / shadelab, the two timed in the same run, interleaved."
               if has_base else "")
        )

    notes = []
    if any(len(v) > 1 for v in runs.ms.values()):
        notes.append(f"largest spread of the per-run medians in a cell: {100 * runs.spread():.0f} %")
    if runs.loads:
        notes.append(
            f"1-minute load average before the runs: median {statistics.median(runs.loads):.1f},"
            f" max {max(runs.loads):.1f} ({os.cpu_count()} logical cpus; a load above ~1"
            " means other work shared the cores)"
        )
    if runs.failed:
        notes.append("failed runs: " + ", ".join(f"{s}/{c} {t} t{n} ×{k}" for (s, c, t, n), k in runs.failed.items()))
    if notes:
        parts.append("\n".join("- " + n for n in notes))
    print("\n\n".join(parts))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
